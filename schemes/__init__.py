"""Hydro scheme plugins: one sub-package per scheme, each exposing ``SCHEME`` (sphcore.scheme.Scheme)."""
