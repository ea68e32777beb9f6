"""``[benchmark] max_epochs``: the networks' training capped, everything else untouched."""

from __future__ import annotations

import numpy as np

from continuumlab.models.scaling import cap_epochs
from continuumlab.models.zoo import make_model


def test_the_cap_shortens_the_networks_and_leaves_the_rest():
    rng = np.random.default_rng(0)
    X = rng.uniform(-40, 40, (60, 2))
    Y = np.column_stack([X[:, 0] / 1.5, X[:, 1] / 1.732 - X[:, 0] / 3, -X[:, 1] / 1.732])
    for name, own in (("BNN", 600), ("RNN", 500)):
        model = make_model(name, window=1) if name == "RNN" else make_model(name)
        capped, note = cap_epochs(name, model, 12)
        assert capped is not model and model.get_params()["max_epochs"] == own  # a copy
        assert capped.get_params()["max_epochs"] == 12
        assert capped.get_params()["patience"] == 12
        assert note is not None and f"at most 12 epochs (of {own})" in note
        capped.fit(X, Y)
        assert 1 <= len(capped.history_["epoch"]) <= 12  # trained for 12 epochs at most
    # a cap above the network's own epochs, or a model without epochs: unchanged, no note
    bnn = make_model("BNN")
    assert cap_epochs("BNN", bnn, 10_000) == (bnn, None)
    gb = make_model("GB")
    assert cap_epochs("GB", gb, 12) == (gb, None)
