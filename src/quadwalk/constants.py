"""Physical constants every stage shares (SI units)."""

#: Gravitational acceleration, m/s^2.
G = 9.81

__all__ = ["G"]
