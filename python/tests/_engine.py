"""What the engine tests share: the rcnav package with its compiled extension."""
import os

import pytest


def engine():
    """rcnav with its engine extension. Without the extension the calling test module is skipped,
    unless RCNAV_REQUIRE_ENGINE is set (ctest sets it): then the ImportError fails it."""
    rcnav = pytest.importorskip("rcnav")
    try:
        rcnav.ESN
    except ImportError as e:
        if os.environ.get("RCNAV_REQUIRE_ENGINE"):
            raise
        pytest.skip(str(e), allow_module_level=True)
    return rcnav
