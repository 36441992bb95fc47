; grid-visit: a robot visits every cell of a grid (after the IPC-2018 visitall)
(define (domain grid-visit)
  (:requirements :strips :typing)
  (:types place)
  (:predicates (at-robot ?p - place) (connected ?p - place ?q - place) (visited ?p - place))
  (:action move
    :parameters (?from - place ?to - place)
    :precondition (and (at-robot ?from) (connected ?from ?to))
    :effect (and (at-robot ?to) (visited ?to) (not (at-robot ?from)))))
