; one city, one truck, two packages: loading a package and driving off are one exists-step (load-truck
; reads where the truck is, drive-truck changes it, and load-truck comes first in the order of the terms)
(define (problem logistics-1) (:domain logistics)
  (:objects p1 p2 t1 l1 l2 c1)
  (:init (package p1) (package p2) (truck t1) (location l1) (location l2) (city c1)
         (in-city l1 c1) (in-city l2 c1) (at t1 l1) (at p1 l1) (at p2 l2))
  (:goal (and (at p1 l2) (at p2 l1))))
