; c3 -> c0: H* = 3 and the one plan is (hop c3 c2) (hop c2 c1) (hop c1 c0).
; Regression: holds(flag,0) is simplified away as false once step 1 is grounded, and
; clingo keeps its symbol with literal 0, whose solver literal is *true*: the int
; propagator then read a wrong state and pruned every plan.
(define (problem hop-back) (:domain hop)
  (:objects c0 c1 c2 c3 - cell)
  (:init (at c3) (next c0 c1) (next c1 c2) (next c2 c3)
         (= (pos c0) 0) (= (pos c1) 1) (= (pos c2) 2) (= (pos c3) 3))
  (:goal (at c0)))
