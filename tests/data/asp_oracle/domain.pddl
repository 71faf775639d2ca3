; A lamp that is either on or off.  Its relaxed goal (on and off) is reachable
; in one step, so the relaxed bound never refutes a horizon; the real goal is
; unreachable, which SymK proves at once (tests/test_asp_oracle.py).
(define (domain asp-oracle)
  (:requirements :strips)
  (:predicates (on) (off))
  (:action switch-on :parameters () :precondition (off) :effect (and (on) (not (off))))
  (:action switch-off :parameters () :precondition (on) :effect (and (off) (not (on)))))
