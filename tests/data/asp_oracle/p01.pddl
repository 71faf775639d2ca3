(define (problem asp-oracle-p01)
  (:domain asp-oracle)
  (:init (off))
  (:goal (and (on) (off))))
