"""The Dataset: measured (or simulated) rows of inputs and outputs, and its readers.

>>> from continuumlab.data import Dataset

The table (:mod:`~continuumlab.data.dataset`), its Parquet file with checksums
(:mod:`~continuumlab.data.integrity`), users' CSV files
(:mod:`~continuumlab.data.csvfile`, :mod:`~continuumlab.data.reading`), what counts
as a number (:mod:`~continuumlab.data.numbers`), units and column names, and the
repeats of one pose (:mod:`~continuumlab.data.grouping`). Collecting data on a robot
is :mod:`continuumlab.collection`; splitting it is :mod:`continuumlab.evaluate`.
"""

from __future__ import annotations

from continuumlab.data.dataset import Dataset

__all__ = ["Dataset"]
