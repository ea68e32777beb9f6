"""continuumlab.models."""
