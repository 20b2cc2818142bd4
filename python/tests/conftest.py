"""The tests import the installed package. When pytest runs from ``python/`` (``python -m
pytest`` puts the working folder first), the source folder ``python/geso`` would shadow it;
without the compiled extension in it (a ``pip install ./python``, not an editable install) it
is taken off ``sys.path``."""

import pathlib
import sys

_SOURCE = pathlib.Path(__file__).resolve().parents[1]
if not any(p.suffix in (".so", ".pyd") for p in _SOURCE.joinpath("geso").glob("_geso*")):
    sys.path[:] = [p for p in sys.path if pathlib.Path(p or ".").resolve() != _SOURCE]

import os

import pytest


@pytest.fixture
def geso_bin():
    """The ``geso`` binary the round-trip tests call: ``$GESO_BIN``, else target/debug."""
    exe = os.environ.get("GESO_BIN", str(_SOURCE.parent / "target" / "debug" / "geso"))
    assert os.path.exists(exe), f"the geso binary is needed at {exe} (cargo build -p geso, or set GESO_BIN)"
    return exe


@pytest.fixture
def ticks_during():
    """``ticks_during(work)``: how often a second thread ticked (every 5 ms) while ``work()``
    ran; with the interpreter lock held throughout it could not have ticked."""
    import threading
    import time

    def run(work):
        ticks = []
        stop = threading.Event()

        def tick():
            while not stop.is_set():
                ticks.append(1)
                time.sleep(0.005)

        th = threading.Thread(target=tick)
        th.start()
        start = len(ticks)
        work()
        during = len(ticks) - start
        stop.set()
        th.join()
        return during

    return run
