; Legged locomotion (paper section 5; docs/domains.md).
; A four-legged robot on a grid with occupied cells.  A leg is on the ground
; at a cell (leg-at + on-ground) or lifted (neither).  The centre of mass (CM)
; is over one cell.  Cell coordinates are the static functions (x ?c) (y ?c);
; each leg's nominal direction is (sx ?l) (sy ?l).
;
; Checks (domains/legged.py):
;   reachable ?l ?foot ?cm  pure: foot within the leg's distance range and
;                           sector relative to the CM
;   balanced                state-dependent: CM inside the support polygon of
;                           the grounded feet, with a stability margin; it
;                           must hold in every state (always).
;
; Grounding: place carries the CM cell ?m as a parameter (so the reachable
; atom is a plain precondition, not an existential over all cells) and ?m is
; restricted by the static (near ?c ?m): |dx|, |dy| <= floor(R_MAX), the
; bounding box of the leg's range.  That gives 4 legs x 100 cells x 25 = 10^4
; ground place actions instead of 4 x 10^4.  near is only a bounding box: the
; ring and the sector are the reachable check's job.
;
; move-cm: every grounded leg's foot must stay reachable from the new CM cell.
; It is written per leg, "lifted, or some cell it stands on is reachable", not
; as "no foot on a cell unreachable from ?to" (forall leg, cell: leg-at ->
; reachable), which is the same condition in every reachable state (a grounded
; leg stands on exactly one cell, a lifted one on none), but whose ASP form
; makes clasp explain "move-cm possible" by listing every unreachable cell's
; leg-at atom: lemmas of ~500 literals on p20 against ~250, and 42 % fewer
; conflicts (docs/asp-scaling.md, "Legged: the move-cm precondition").
(define (domain legged)
  (:requirements :strips :typing :negative-preconditions :universal-preconditions
                 :existential-preconditions :disjunctive-preconditions :attachments)
  (:types leg cell)
  (:predicates
    (leg-at ?l - leg ?c - cell)    ; the foot of ?l stands on ?c
    (on-ground ?l - leg)           ; ?l is on the ground
    (cm-at ?c - cell)              ; the CM is over ?c
    (occupied ?c - cell)           ; static: nothing may stand on ?c
    (adjacent ?a ?b - cell)        ; static: 4-neighbours
    (near ?c ?m - cell)            ; static: ?c within the leg-range box around ?m
    (goal-cell ?c - cell))         ; static: the goal cell (for pictures)
  (:functions (x ?c - cell) (y ?c - cell) (sx ?l - leg) (sy ?l - leg))
  (:attachments
    (:check (reachable ?l - leg ?foot - cell ?cm - cell) :python "legged:reachable")
    (:check (balanced) :reads (leg-at on-ground cm-at) :python "legged:balanced"))
  (:constraints (always (balanced)))

  (:action lift
    :parameters (?l - leg ?c - cell)
    :precondition (and (on-ground ?l) (leg-at ?l ?c))
    :effect (and (not (on-ground ?l)) (not (leg-at ?l ?c))))

  (:action place
    :parameters (?l - leg ?c - cell ?m - cell)
    :precondition (and (not (on-ground ?l)) (cm-at ?m) (near ?c ?m) (not (occupied ?c))
                       (forall (?o - leg) (not (leg-at ?o ?c)))
                       (reachable ?l ?c ?m))
    :effect (and (on-ground ?l) (leg-at ?l ?c)))

  (:action move-cm
    :parameters (?from ?to - cell)
    :precondition (and (cm-at ?from) (adjacent ?from ?to) (not (occupied ?to))
                       (forall (?o - leg) (or (not (on-ground ?o))
                                              (exists (?c - cell) (and (leg-at ?o ?c) (reachable ?o ?c ?to))))))
    :effect (and (not (cm-at ?from)) (cm-at ?to))))
