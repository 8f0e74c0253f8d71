"""The paper's facts: one set of numbers across cpg, graspopt.hand and sim2d."""

from __future__ import annotations

import inspect

import cpg
from sim2d import Scenario, paper
from sim2d.state import hand_consts


def test_the_packages_hold_the_same_paper_constants():
    paper.check_consistent()
    sc = Scenario()
    assert sc.cpg == paper.TABLE_I
    assert sc.inhibition == paper.INHIBITION
    assert inspect.signature(cpg.mutual_inhibition).parameters["inhibition"].default == paper.INHIBITION
    assert tuple(sc.hand.lower) == paper.JOINT_LIMITS.lower and tuple(sc.hand.upper) == paper.JOINT_LIMITS.upper
    assert tuple(hand_consts(sc).finger_neuron) == tuple(paper.FINGER_NEURON)


def test_targets_are_the_figures():
    t = paper.targets()
    assert set(t) == set(paper.DIAMETERS)
    assert t[0.050][0] == 7.9 and t[0.075][3] == paper.FIGURES[3].at_75mm
