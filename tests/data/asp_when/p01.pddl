; Known answer: H* = 3, exactly two feasible plans
;   (walk c0 c1) (walk c1 c0) (walk c0 c3)   and   (walk c0 c3) (walk c3 c0) (walk c0 c1);
; classically (checks ignored) also the walks through the cursed c2.
(define (problem lamp-1) (:domain lamp)
  (:objects c0 c1 c2 c3 - cell)
  (:init (at c0) (next c0 c1) (next c1 c2) (next c2 c3) (next c0 c3))
  (:goal (and (lit c1) (lit c3))))
