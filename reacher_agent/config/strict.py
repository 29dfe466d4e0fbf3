"""The base of every model a user writes in YAML (a run's configuration, its environment
parameters' samplers and curricula, a sweep file): an unknown key is an error that names it,
and values are read as YAML gives them (``strict=False``: ``1`` is a float where a float is
wanted)."""

from __future__ import annotations

from pydantic import BaseModel, ConfigDict


class Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", strict=False)
