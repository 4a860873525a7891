"""A view of a bus that has only the ServoBus protocol's members: what uses more fails."""

from __future__ import annotations

from typing import Any

from sim2real.hal.types import ServoBus

#: every member the protocol declares (methods and attributes)
PROTOCOL_MEMBERS = frozenset(
    {name for name in vars(ServoBus) if not name.startswith("_")}
    | set(ServoBus.__annotations__)
    | {"__enter__", "__exit__"}
)


class ProtocolOnly:
    """Wraps a bus; any attribute outside ``PROTOCOL_MEMBERS`` raises AttributeError."""

    def __init__(self, bus: Any) -> None:
        object.__setattr__(self, "_bus", bus)

    def __getattr__(self, name: str) -> Any:
        if name not in PROTOCOL_MEMBERS:
            raise AttributeError(f"{name!r} is not part of the ServoBus protocol")
        return getattr(self._bus, name)

    def __enter__(self) -> ProtocolOnly:
        self._bus.__enter__()
        return self

    def __exit__(self, *exc: object) -> None:
        self._bus.__exit__(*exc)
