; two robots on a line of three places; every item is seen from two places
(define (problem scan-p01) (:domain scan)
  (:objects r1 r2 - robot a b c - place i1 i2 i3 - item)
  (:init (at r1 a) (at r2 c)
         (conn a b) (conn b a) (conn b c) (conn c b)
         (sees a i1) (sees b i1) (sees b i2) (sees c i2) (sees c i3) (sees a i3))
  (:goal (and (scanned i1) (scanned i2) (scanned i3) (at r1 b))))
