; The goal holds initially: H* = 0 and the one plan is the empty plan.
(define (problem hop-0) (:domain hop)
  (:objects c0 c1 - cell)
  (:init (at c0) (next c0 c1) (= (pos c0) 0) (= (pos c1) 1))
  (:goal (at c0)))
