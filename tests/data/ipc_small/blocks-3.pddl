; Three blocks for the vendored IPC blocks domain (tests/data/ipc/blocks): small enough for the
; reference backend, with the multi-predicate invariant groups of the full problems.
(define (problem b3) (:domain blocks)
  (:objects a b c)
  (:init (clear a) (on a b) (on b c) (ontable c) (handempty))
  (:goal (and (on c b) (on b a))))
