; A hand-made domain exercising every feature the asp backend compiles:
; equality, disjunction, implication, exists/forall in preconditions and
; goals, conditional and universal effects, action costs, and checks that are
; pure or state-dependent, positive or negated, in preconditions, goals and
; always-constraints.  The checks are in featchecks.py; known answers in
; tests/test_asp.py.
(define (domain feat)
  (:requirements :typing :negative-preconditions :equality :adl :action-costs :attachments)
  (:types room ball)
  (:predicates (at ?r - room) (ball-at ?b - ball ?r - room) (holding ?b - ball)
               (link ?a ?b - room) (painted ?r - room))
  (:functions (total-cost) (dist ?a ?b - room))
  (:attachments
    (:check (door-open ?a ?b - room) :python "featchecks:door_open")
    (:check (heavy ?b - ball) :python "featchecks:heavy")
    (:check (lit) :reads (at painted) :python "featchecks:lit")
    (:check (calm) :reads (holding) :python "featchecks:calm"))
  (:constraints (always (calm)))
  (:action move
    :parameters (?a ?b - room)
    :precondition (and (at ?a) (not (= ?a ?b)) (or (link ?a ?b) (link ?b ?a)) (door-open ?a ?b))
    :effect (and (not (at ?a)) (at ?b) (increase (total-cost) (dist ?a ?b))
                 (forall (?x - ball) (when (holding ?x) (and (not (ball-at ?x ?a)) (ball-at ?x ?b))))))
  (:action pick
    :parameters (?x - ball ?r - room)
    :precondition (and (at ?r) (ball-at ?x ?r) (not (heavy ?x)) (forall (?y - ball) (not (holding ?y))))
    :effect (and (holding ?x) (increase (total-cost) 1)))
  (:action drop
    :parameters (?x - ball ?r - room)
    :precondition (and (at ?r) (holding ?x))
    :effect (and (not (holding ?x)) (increase (total-cost) 1)))
  (:action paint
    :parameters (?r - room)
    :precondition (and (at ?r) (not (painted ?r)) (not (lit)))
    :effect (and (painted ?r) (increase (total-cost) 2))))
