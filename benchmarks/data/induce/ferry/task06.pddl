(define (problem ferry-6) (:domain ferry)
  (:objects l0 l1 l2 l3 l4 l5 l6 l7 - location c0 c1 c2 c3 c4 c5 c6 - car)
  (:init (at-ferry l0) (empty-ferry) (at c0 l7) (at c1 l2) (at c2 l4) (at c3 l2) (at c4 l2) (at c5 l0) (at c6 l5))
  (:goal (and (at c0 l3) (at c1 l0) (at c2 l6) (at c3 l6) (at c4 l1) (at c5 l5) (at c6 l2))))
