(define (problem ferry-4) (:domain ferry)
  (:objects l0 l1 l2 l3 l4 l5 - location c0 c1 c2 c3 c4 - car)
  (:init (at-ferry l0) (empty-ferry) (at c0 l0) (at c1 l4) (at c2 l2) (at c3 l0) (at c4 l3))
  (:goal (and (at c0 l1) (at c1 l4) (at c2 l4) (at c3 l5) (at c4 l1))))
