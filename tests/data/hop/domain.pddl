; A token hops along a line of cells; a pure check forbids some hops and a
; state-dependent check forbids standing on a "bad" cell while a flag is set.
(define (domain hop)
  (:requirements :typing :negative-preconditions :attachments)
  (:types cell)
  (:predicates (at ?c - cell) (next ?a ?b - cell) (flag))
  (:functions (pos ?c - cell))
  (:attachments
    (:check (can-hop ?a ?b - cell) :python "hopchecks:can_hop")
    (:check (safe) :reads (at flag) :python "hopchecks:safe"))
  (:constraints (always (safe)))
  (:action hop
    :parameters (?a ?b - cell)
    :precondition (and (at ?a) (or (next ?a ?b) (next ?b ?a)) (can-hop ?a ?b))
    :effect (and (not (at ?a)) (at ?b)))
  (:action toggle
    :parameters ()
    :precondition (and)
    :effect (and (when (flag) (not (flag))) (when (not (flag)) (flag)))))
