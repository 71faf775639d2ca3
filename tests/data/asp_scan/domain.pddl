; tests/test_asp_projection.py: scan's ?p is determined by the state (the
; robot is at one place: the at-most-one group of at with ?r fixed), so the
; asp encoding drops it (attachplan/asp/projection.py) and reads it back.
(define (domain scan)
  (:requirements :strips :typing :negative-preconditions)
  (:types robot place item)
  (:predicates (at ?r - robot ?p - place) (conn ?a ?b - place) (sees ?p - place ?i - item)
               (scanned ?i - item))
  (:action go
    :parameters (?r - robot ?a ?b - place)
    :precondition (and (at ?r ?a) (conn ?a ?b))
    :effect (and (not (at ?r ?a)) (at ?r ?b)))
  (:action scan
    :parameters (?r - robot ?p - place ?i - item)
    :precondition (and (at ?r ?p) (sees ?p ?i) (not (scanned ?i)))
    :effect (scanned ?i)))
