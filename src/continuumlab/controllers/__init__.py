"""continuumlab.controllers."""
