"""The physics prior: the prior robot's inverse solve, cached, and its saved record."""

from __future__ import annotations

import copy

import numpy as np
import pytest
from sklearn.base import clone
from sklearn.linear_model import Ridge

from continuumlab.collection.prior import PriorInverse, PriorRecord, load_prior
from continuumlab.errors import ContinuumLabError, ModelError
from continuumlab.models.residual import PriorResidual
from continuumlab.robot.design import RobotDesign

DESIGN = RobotDesign.preset("ideal", segments=1)


def test_prior_caches_its_solves_and_copies_share_them():
    prior = PriorInverse(DESIGN)
    a = prior([[5.0, 0.0], [0.0, 5.0], [5.0, 0.0]])
    assert prior.n_solved == 2
    np.testing.assert_array_equal(a[0], a[2])
    assert copy.deepcopy(prior) is prior
    wrapped = clone(PriorResidual(Ridge(), prior))
    assert wrapped.prior is prior


def test_prior_record_round_trip(tmp_path):
    prior = PriorInverse(DESIGN, name="ideal")
    path = prior.record().save(tmp_path)
    back = PriorRecord.load(path).inverse()
    assert back.design == DESIGN and back.name == "ideal"
    assert prior.to_dict()["schema_version"] == 1


def test_bad_priors_are_one_line_errors(tmp_path):
    with pytest.raises(ContinuumLabError, match="neither a preset"):
        load_prior(str(tmp_path / "nope.json"))
    with pytest.raises(ContinuumLabError, match="finite"):
        PriorInverse(DESIGN)([[np.nan, 0.0]])
    with pytest.raises(ModelError, match="needs a prior"):
        PriorResidual(Ridge()).fit(np.zeros((3, 2)), np.zeros((3, 3)))
