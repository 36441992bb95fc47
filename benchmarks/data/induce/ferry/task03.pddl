(define (problem ferry-3) (:domain ferry)
  (:objects l0 l1 l2 l3 l4 - location c0 c1 c2 c3 - car)
  (:init (at-ferry l0) (empty-ferry) (at c0 l0) (at c1 l2) (at c2 l3) (at c3 l4))
  (:goal (and (at c0 l1) (at c1 l0) (at c2 l3) (at c3 l1))))
