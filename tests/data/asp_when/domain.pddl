; Checks in conditional effects (positive and negated) and a pure check under
; always: walking into a bright cell lights it, into a dark one unlights it;
; no state may have the walker on a cursed cell.  Checks in lampchecks.py.
(define (domain lamp)
  (:requirements :typing :negative-preconditions :conditional-effects :disjunctive-preconditions
                 :universal-preconditions :attachments)
  (:types cell)
  (:predicates (at ?c - cell) (lit ?c - cell) (next ?a ?b - cell))
  (:attachments
    (:check (bright ?c - cell) :python "lampchecks:bright")
    (:check (cursed ?c - cell) :python "lampchecks:cursed"))
  (:constraints (always (forall (?c - cell) (imply (at ?c) (not (cursed ?c))))))
  (:action walk
    :parameters (?a ?b - cell)
    :precondition (and (at ?a) (or (next ?a ?b) (next ?b ?a)))
    :effect (and (not (at ?a)) (at ?b)
                 (when (bright ?b) (lit ?b))
                 (when (not (bright ?b)) (not (lit ?b))))))
