"""Batch stage: data sets of many walks, made on every core or a Ray cluster, and crowds.

It owns what runs many walks at once from one description: ``quadwalk batch``
data sets (:mod:`~quadwalk.batch.spec` the spec and its defaults,
:mod:`~quadwalk.batch.items` what each item walks, drawn from the seed and
its index alone, :mod:`~quadwalk.batch.run` shards, workers, resuming and the
manifest, :mod:`~quadwalk.batch.pixels` the optional renders with 2D joint
labels and cameras) and ``quadwalk crowd`` scenes of several dogs walked
together (:mod:`~quadwalk.batch.crowd`). It reads the library's walks and
writes files; it never changes how a dog walks.
"""

from quadwalk.batch.spec import DEFAULTS, BatchSpec, SpecError, load_spec, parse_spec

__all__ = ["DEFAULTS", "BatchSpec", "SpecError", "load_spec", "parse_spec"]
