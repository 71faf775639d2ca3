; hop with a bypass c0 -> c2; the goal needs the flag up on an even cell.
; Known answer: H* = 2 with exactly two plans: (toggle)(hop c0 c2) and (hop c0 c2)(toggle).
(define (problem hop-bypass) (:domain hop)
  (:objects c0 c1 c2 c3 - cell)
  (:init (at c0) (next c0 c1) (next c1 c2) (next c2 c3) (next c0 c2)
         (= (pos c0) 0) (= (pos c1) 1) (= (pos c2) 2) (= (pos c3) 3))
  (:goal (and (at c2) (flag))))
