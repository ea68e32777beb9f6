"""continuumlab.data."""
