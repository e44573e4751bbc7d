"""Suite-wide test set-up: tests marked `liggghts` need the LIGGGHTS executable (CI
installs it; a machine without it skips them, saying what to install)."""
import shutil

import pytest


def pytest_runtest_setup(item):
    """Skip tests marked `liggghts` when the executable is not installed."""
    if item.get_closest_marker("liggghts") and shutil.which("liggghts") is None:
        pytest.skip("LIGGGHTS is not installed (apt-get install -y --no-install-recommends "
                    "liggghts)")
