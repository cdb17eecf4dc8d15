"""Hand-made problems like the paper's, in the text format (parsed with :func:`ppp_jax.io.parse_text`).

Movables are listed in the row-major order of their anchors in ``[start]`` (the "problem order"
that the flat planner follows).
"""

from __future__ import annotations

from ppp_jax.io import parse_text
from ppp_jax.world import Problem

TEXTS: dict[str, str] = {}

TEXTS["flat"] = """
; name: flat
; Two boxes in an open room, each a few pushes from its goal: any order works.
[start]
############
#@         #
#  A       #
#          #
#      B   #
#          #
############

[goal]
############
#          #
#     A    #
#          #
#          #
#      B   #
############
"""

TEXTS["dead_end"] = """
; name: dead_end
; A dead-end corridor: B must go deep before A closes the mouth (GPG edge B -> A), although A
; comes first in problem order, so the flat order fails.
[start]
##############
#@     #######
#  A   #######
#  B         #
#      #######
#      #######
##############

[goal]
##############
#      #######
#      #######
#         A B#
#      #######
#      #######
##############
"""

TEXTS["narrow_passage"] = """
; name: narrow_passage
; A sits in the one-cell passage between two rooms: it must leave first (IPG edge A -> B),
; although B comes first in problem order.
[start]
###############
#      #      #
#  B   #      #
#@     A      #
#      #      #
#      #      #
###############

[goal]
###############
#      #      #
#      #   B  #
#             #
#      # A    #
#      #      #
###############
"""

TEXTS["one_aside"] = """
; name: one_aside
; A waits at the mouth of a dead end, in B's way (IPG A -> B), and its goal closes the corridor
; before B's (GPG B -> A): a 2-cycle. Moving A aside first makes the problem linear.
[start]
##############
#      #######
#      #######
#@ B  A      #
#      #######
#      #######
##############

[goal]
##############
#      #######
#      #######
#         A B#
#      #######
#      #######
##############
"""

TEXTS["two_aside"] = """
; name: two_aside
; Two copies of the one_aside gadget in one room: A and C must both be moved aside first.
[start]
##############
#      #######
#      #######
#@ B  A      #
#      #######
#      #######
#  D  C      #
#      #######
#      #######
##############

[goal]
##############
#      #######
#      #######
#         A B#
#      #######
#      #######
#         C D#
#      #######
#      #######
##############
"""

TEXTS["corner_trap"] = """
; name: corner_trap
; A starts in a corner, where no push can move it: unsolvable (it cannot reach its goal even alone).
[start]
##########
#A       #
#   @    #
#     B  #
#        #
##########

[goal]
##########
#        #
#   A    #
#  B     #
#        #
##########
"""

TEXTS["shapes"] = """
; name: shapes
; A 2x2 block X and a 1x3 bar A (pushed sideways only from its middle cell) trade places around a
; pillar; X's goal covers A's start, so A must leave first. Then the robot parks top left.
[start]
################
#              #
#  XX    ###   #
#  XX    ###   #
#              #
#   @      AAA #
#              #
################

[goal]
################
#@             #
#        ###   #
#        ###   #
#  AAA         #
#           XX #
#           XX #
################
"""

TEXTS["eight"] = """
; name: eight
; Eight boxes fill two one-wide bays, deepest slot first (like the paper's Fig. 13); the problem
; order (row-major) is not a valid one, so the flat order fails.
[start]
##################
#                #
#  A  B  C  D    #
#                #
#                #
#  E  F  G  H    #
#                #
#@               #
##### ###### #####
##### ###### #####
##### ###### #####
##### ###### #####
##################

[goal]
##################
#                #
#                #
#                #
#                #
#                #
#                #
#                #
#####F######H#####
#####B######D#####
#####E######G#####
#####A######C#####
##################
"""

TEXTS["parked"] = """
; name: parked
; A already stands at its goal and must stay put; B moves, then the robot parks bottom right.
[start]
##########
#@       #
#  A     #
#     B  #
#        #
##########

[goal]
##########
#        #
#  A   B #
#        #
#       @#
##########
"""

TEXTS["tiny_linear"] = """
; name: tiny_linear
; A tiny dead end: B must go deep first; A waits out of the way (small enough for the exact planner).
[start]
#########
#    ####
#  A ####
#@   B  #
#    ####
#########

[goal]
#########
#    ####
#    ####
#     AB#
#    ####
#########
"""

TEXTS["tiny_nonlinear"] = """
; name: tiny_nonlinear
; The one_aside gadget in miniature: A blocks B, and A's goal closes the dead end before B's.
[start]
#########
#    ####
#    ####
#@  AB  #
#    ####
#    ####
#########

[goal]
#########
#    ####
#    ####
#     AB#
#    ####
#    ####
#########
"""

TEXTS["doorway"] = """
; name: doorway
; A sits at its goal in the only doorway; B and its goal are on the far side. Linear by a loop push:
; A is pushed into the far room and back to its goal, which leaves the robot beyond the doorway.
[start]
##########
#  #     #
#@ A     #
#  # B   #
#  #     #
##########

[goal]
##########
#  #     #
#  A     #
#  #  B  #
#  #     #
##########
"""

TEXTS["fan_out"] = """
; name: fan_out
; B must go deep into the corridor before A closes its mouth, and C before D takes C's place. A is
; closest to the robot: without precedence, every wrong order is searched, and "all" recurses into
; each of the several contacts that C, D and A have in the open room, "components" once per room.
[start]
##############
#      #######
#  B D #######
#            #
# AC   #######
#@     #######
##############

[goal]
##############
#      #######
#   C  #######
#     A     B#
#  D   #######
#      #######
##############
"""


def problem(name: str) -> Problem:
    """The hand-made problem ``name``."""
    return parse_text(TEXTS[name], f"{name}.txt")
