"""Plumbing every headchair package shares; no node, topic or parameter lives here."""
