; Two cars for the vendored IPC ferry domain (tests/data/ipc/ferry): small enough for the reference
; backend, with the multi-predicate invariant groups of the full problems.
(define (problem f2) (:domain ferry)
  (:objects l0 l1 l2 c0 c1)
  (:init (location l0) (location l1) (location l2) (car c0) (car c1)
         (not-eq l0 l1) (not-eq l1 l0) (not-eq l0 l2) (not-eq l2 l0) (not-eq l1 l2) (not-eq l2 l1)
         (empty-ferry) (at c0 l0) (at c1 l1) (at-ferry l2))
  (:goal (and (at c0 l1) (at c1 l0))))
