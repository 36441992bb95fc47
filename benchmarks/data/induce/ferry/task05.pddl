(define (problem ferry-5) (:domain ferry)
  (:objects l0 l1 l2 l3 l4 l5 l6 - location c0 c1 c2 c3 c4 c5 - car)
  (:init (at-ferry l0) (empty-ferry) (at c0 l4) (at c1 l5) (at c2 l0) (at c3 l0) (at c4 l1) (at c5 l0))
  (:goal (and (at c0 l5) (at c1 l4) (at c2 l0) (at c3 l6) (at c4 l1) (at c5 l5))))
