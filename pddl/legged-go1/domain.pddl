; Legged locomotion with a real quadruped, the Unitree Go1 of example-robot-data
; (docs/robots.md; the actions are those of pddl/legged/domain.pddl).
; A leg is on the ground at a cell (leg-at + on-ground) or lifted (neither).
; The centre of mass (CM) cell is the cell the body stands over.  Cell
; coordinates are (x ?c) (y ?c), one unit = 0.2 m; (sx ?l) (sy ?l) give each
; leg's side (only for pictures).
;
; Checks (domains/legged_go1.py; need pip install "attachplan[robots]"):
;   reachable ?l ?foot ?cm  pure: the Go1 leg's own inverse kinematics, with
;                           the URDF's joint limits, from the body over ?cm
;                           to the foot sphere on ?foot
;   balanced                state-dependent: the robot's real centre of mass
;                           (grounded legs at their IK configurations) inside
;                           the support polygon of the feet's contact points,
;                           at least one foot radius from its edge; it must
;                           hold in every state (always).
;
; (near ?c ?m): |dx|, |dy| <= 2 (legged_go1.NEAR_BOX), a box around every
; cell a leg can reach; the reach itself is the reachable check's job.
(define (domain legged-go1)
  (:requirements :strips :typing :negative-preconditions :universal-preconditions
                 :existential-preconditions :disjunctive-preconditions :attachments)
  (:types leg cell)
  (:predicates
    (leg-at ?l - leg ?c - cell)    ; the foot of ?l stands on ?c
    (on-ground ?l - leg)           ; ?l is on the ground
    (cm-at ?c - cell)              ; the body stands over ?c
    (occupied ?c - cell)           ; static: nothing may stand on ?c
    (adjacent ?a ?b - cell)        ; static: 4-neighbours
    (near ?c ?m - cell)            ; static: ?c within the leg-range box around ?m
    (goal-cell ?c - cell))         ; static: the goal cell (for pictures)
  (:functions (x ?c - cell) (y ?c - cell) (sx ?l - leg) (sy ?l - leg))
  (:attachments
    (:check (reachable ?l - leg ?foot - cell ?cm - cell) :python "legged_go1:reachable")
    (:check (balanced) :reads (leg-at on-ground cm-at) :python "legged_go1:balanced"))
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
