; Two hands on a line of cells, always side by side (tests/test_asp_pairs.py): the delete
; relaxation lets (l-at ?a) and (r-at ?b) hold for any two cells, the reachable pairs are the
; neighbouring ones, so attachplan/asp/pairs.py keeps only those ground actions of shift, back
; and mark.  lift-left deletes (l-at ?a) without requiring it.
(define (domain asp-pairs)
  (:requirements :strips :typing)
  (:types cell)
  (:predicates (l-at ?c - cell) (r-at ?c - cell) (succ ?a ?b - cell) (free) (marked ?c - cell))
  (:action shift
    :parameters (?a ?b ?c ?d - cell)
    :precondition (and (l-at ?a) (r-at ?b) (succ ?a ?c) (succ ?b ?d))
    :effect (and (not (l-at ?a)) (not (r-at ?b)) (l-at ?c) (r-at ?d)))
  (:action back
    :parameters (?a ?b ?c ?d - cell)
    :precondition (and (l-at ?a) (r-at ?b) (succ ?c ?a) (succ ?d ?b))
    :effect (and (not (l-at ?a)) (not (r-at ?b)) (l-at ?c) (r-at ?d)))
  (:action lift-left
    :parameters (?a ?b - cell)
    :precondition (and (r-at ?b) (succ ?a ?b))
    :effect (and (not (l-at ?a)) (free)))
  (:action mark
    :parameters (?a ?b - cell)
    :precondition (and (l-at ?a) (r-at ?b))
    :effect (marked ?a)))
