"""Queries, one module per resource. Functions take the caller's Session and never commit."""
