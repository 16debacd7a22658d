"""One-line descriptions of pydantic validation errors."""

import pytest
from pydantic import BaseModel, Field, ValidationError

from replaybench.core.validation import describe_validation_error, field_path


class _Step(BaseModel):
    gain_db: float = Field(gt=0)


class _Spec(BaseModel):
    name: str
    steps: list[_Step]


def _error(data) -> ValidationError:
    with pytest.raises(ValidationError) as info:
        _Spec.model_validate(data)
    return info.value


def test_field_path_formats_indices_prefix_and_skips_tags():
    assert field_path(("steps", 1, "gain_db")) == "steps[1].gain_db"
    assert field_path(("steps", 1, "cw", "jn_db"), "impairments", skip={"cw"}) == "impairments.steps[1].jn_db"
    assert field_path(()) == "(top level)"


def test_describe_names_each_field_and_counts_the_rest():
    exc = _error({"steps": [{"gain_db": 1}, {"gain_db": -1}, {"gain_db": "x"}, {}]})
    text = describe_validation_error(exc, limit=2)
    assert text.startswith("field 'name': Field required; "
                           "field 'steps[1].gain_db': Input should be greater than 0")
    assert text.endswith("(+2 more)")
    assert describe_validation_error(exc, "run", limit=1) == "field 'run.name': Field required (+3 more)"
