"""A run's ``receiver:`` mapping → (mode name, ReceiverConfig).

Besides the nested form (``{mode: scalar, tracking: {dll_bw_hz: 1}}``) a flat field name is
accepted when it names exactly one field of one section (``{mode: scalar, dll_bw_hz: 1}``), so
overrides such as ``--set receiver.dll_bw_hz=0.05`` read naturally."""

from __future__ import annotations

from functools import lru_cache

from replaybench.core.errors import ConfigError
from replaybench.receiver.config import ReceiverConfig

__all__ = ["receiver_from_mapping"]

_SECTIONS = ("acquisition", "tracking", "pvt")


@lru_cache(maxsize=1)
def _section_fields() -> dict[str, list[str]]:
    owners: dict[str, list[str]] = {}
    for section in _SECTIONS:
        model = type(getattr(ReceiverConfig(), section))
        for name in model.model_fields:
            owners.setdefault(name, []).append(section)
    return owners


def receiver_from_mapping(data: dict | None) -> tuple[str, ReceiverConfig]:
    """Split the mode from the configuration and validate the rest (errors name the field)."""
    data = dict(data or {})
    mode = data.pop("mode", "scalar")
    if not isinstance(mode, str):
        raise ConfigError(f"receiver.mode must be a mode name, got {mode!r}")
    top = set(ReceiverConfig.model_fields)
    owners = _section_fields()
    nested: dict = {}
    for key, value in data.items():
        if key in top:
            if key in _SECTIONS and isinstance(value, dict):
                nested.setdefault(key, {}).update(value)
            else:
                nested[key] = value
        elif key in owners and len(owners[key]) == 1:
            nested.setdefault(owners[key][0], {})[key] = value
        elif key in owners:
            raise ConfigError(
                f"receiver.{key} is ambiguous: give it as one of "
                + ", ".join(f"{s}.{key}" for s in owners[key])
            )
        else:
            raise ConfigError(f"receiver.{key} is not a receiver setting")
    return mode, ReceiverConfig.from_dict(nested)
