"""Shipped sweep files (`cosim sweep NAME`)."""
