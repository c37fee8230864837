"""pytest-only helpers of the NAO runner tests: the skip marker for a missing ``qi``.

The fake robot is :class:`pcpg.testing.fake_nao.FakeRobot`; the pattern whose sticks cross is
:func:`pcpg.testing.crossing_pattern`.
"""

from __future__ import annotations

import pytest


def has_qi() -> bool:
    try:
        import qi  # noqa: F401
    except ImportError:
        return False
    return True


needs_qi = pytest.mark.skipif(not has_qi(), reason="the qi package (NAOqi messaging, pcpg[nao]) is not installed")
