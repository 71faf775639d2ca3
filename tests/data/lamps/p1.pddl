(define (problem lamps-1) (:domain lamps)
  (:objects l1 l2 l3 l4 - lamp s1 s2 - switch)
  (:init)
  (:goal (and (on l1) (on l4))))
