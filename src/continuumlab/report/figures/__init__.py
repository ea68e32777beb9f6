"""Figures of every stage; one module per stage, one shared style."""
