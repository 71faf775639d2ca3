; Lamps on a shared circuit (tests/test_refutations.py): a pure check says
; which switch is wired to which lamp, a state-dependent one that lamps l1 and
; l2 must not burn together.  Both checks explain their failures (Refuted).
(define (domain lamps)
  (:requirements :typing :negative-preconditions :attachments)
  (:types lamp switch)
  (:predicates (on ?l - lamp))
  (:attachments
    (:check (wired ?l - lamp ?s - switch) :python "lampchecks:wired")
    (:check (power-ok) :reads (on) :python "lampchecks:power_ok"))
  (:constraints (always (power-ok)))
  (:action switch-on
    :parameters (?l - lamp ?s - switch)
    :precondition (and (not (on ?l)) (wired ?l ?s))
    :effect (on ?l))
  (:action switch-off
    :parameters (?l - lamp)
    :precondition (on ?l)
    :effect (not (on ?l))))
