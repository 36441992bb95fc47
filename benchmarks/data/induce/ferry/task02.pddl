(define (problem ferry-2) (:domain ferry)
  (:objects l0 l1 l2 l3 - location c0 c1 c2 - car)
  (:init (at-ferry l0) (empty-ferry) (at c0 l0) (at c1 l2) (at c2 l2))
  (:goal (and (at c0 l3) (at c1 l2) (at c2 l2))))
