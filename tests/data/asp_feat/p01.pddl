; Known answer: H* = 5 with exactly two feasible plans
;   (move r0 r1) (move r1 r2) (pick bX r2) (move r2 r3) (paint r3)   for X in {3, 4},
; cost 1 + 2 + 1 + 3 + 2 = 9.  Classically there are more length-5 plans:
; through the one-way closed door r0 -> r3, picking the heavy b1, or holding b2.
(define (problem feat-1) (:domain feat)
  (:objects r0 r1 r2 r3 - room b1 b2 b3 b4 - ball)
  (:init (at r0) (link r0 r1) (link r1 r2) (link r2 r3) (link r0 r3)
         (ball-at b1 r2) (ball-at b2 r1) (ball-at b3 r2) (ball-at b4 r2)
         (= (dist r0 r1) 1) (= (dist r1 r2) 2) (= (dist r2 r3) 3) (= (dist r0 r3) 1)
         (= (dist r1 r0) 1) (= (dist r2 r1) 2) (= (dist r3 r2) 3) (= (dist r3 r0) 1)
         (= (total-cost) 0))
  (:goal (and (exists (?x - ball) (and (ball-at ?x r3) (not (heavy ?x))))
              (lit)
              (forall (?r - room) (imply (painted ?r) (at ?r)))))
  (:metric minimize (total-cost)))
