"""The base of every model a user writes in YAML (a run's configuration, its environment
parameters' samplers and curricula, a sweep file): an unknown key is an error that names it,
and values are read as YAML gives them (``strict=False``: ``1`` is a float where a float is
wanted). And the kinds of number its keys take."""

from __future__ import annotations

from typing import Annotated

from pydantic import BaseModel, ConfigDict, Field


class Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", strict=False)


class Section(Strict):
    """A section of the run's configuration (an assignment is validated too)."""

    model_config = ConfigDict(extra="forbid", strict=False, validate_assignment=True)


PositiveInt = Annotated[int, Field(gt=0)]
NonNegativeInt = Annotated[int, Field(ge=0)]
PositiveFloat = Annotated[float, Field(gt=0)]
NonNegativeFloat = Annotated[float, Field(ge=0)]
UnitInterval = Annotated[float, Field(gt=0, le=1)]
