(define (problem ferry-1) (:domain ferry)
  (:objects l0 l1 l2 - location c0 c1 - car)
  (:init (at-ferry l0) (empty-ferry) (at c0 l2) (at c1 l2))
  (:goal (and (at c0 l1) (at c1 l1))))
