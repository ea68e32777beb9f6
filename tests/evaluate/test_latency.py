"""The prediction-latency timing: as many single-row calls as its median needs, no more."""

from __future__ import annotations

import time

import numpy as np

from continuumlab.evaluate.fitting import (
    SINGLE_QUERIES,
    SINGLE_QUERIES_MIN,
    SINGLE_QUERY_BUDGET_S,
    prediction_latency,
)


class Slow:
    """A model whose every predict takes at least ``seconds``; it counts its calls."""

    def __init__(self, seconds: float):
        self.seconds, self.rows = seconds, []

    def predict(self, X):
        time.sleep(self.seconds)
        self.rows.append(len(X))
        return np.zeros((len(X), 3))


def test_a_slow_model_gets_the_minimum_of_single_queries():
    # 20 calls of >= 20 ms take >= 0.4 s, past the budget: the timing stops at the minimum,
    # however slow the machine (slower only means later past the budget).
    model = Slow(0.02)
    assert SINGLE_QUERIES_MIN * 0.02 > SINGLE_QUERY_BUDGET_S
    batched_us, single_us = prediction_latency(model, np.zeros((50, 2)))
    assert model.rows[:3] == [50, 50, 50]  # three batched calls over every row
    assert model.rows[3:] == [1] * SINGLE_QUERIES_MIN
    assert single_us >= 0.02e6 and batched_us >= 0.02e6 / 50


def test_a_fast_model_gets_every_single_query():
    model = Slow(0.0)
    prediction_latency(model, np.zeros((5, 2)))
    assert model.rows[3:] == [1] * SINGLE_QUERIES
