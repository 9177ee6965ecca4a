"""Shared test fixtures: free ports, managed processes that are always stopped."""
import os

import pytest

from tools.hil import ManagedProcess, free_udp_port


@pytest.fixture
def processes(tmp_path):
    """Start processes with ``start(name, argv)``; every one is stopped after the test, passed or
    failed, and the test fails if one is left running."""
    started = []

    def start(name, argv):
        p = ManagedProcess(name, argv, str(tmp_path / f"{name}.out"))
        started.append(p)
        return p

    yield start
    for p in started:
        p.stop()
    for p in started:
        try:
            os.kill(p.pid, 0)
            alive = p.proc.poll() is None
        except ProcessLookupError:
            alive = False
        assert not alive, f"{p.name} (pid {p.pid}) is still running"


@pytest.fixture
def udp_port():
    return free_udp_port


#: Test modules that keep a core busy for minutes (campaigns, multi-seed closed loops) or that
#: time real-time processes (fault, HIL, real-client and ArduPilot SITL tests). With `-n 2` they share one xdist
#: worker (``--dist loadgroup`` in the Makefile), so a real-time test never runs beside a
#: campaign: beside one, GPS-outage and GCS-loss tests missed their timing windows.
_ONE_WORKER_MODULES = ("test_envelope", "test_claims", "test_campaign", "test_faults", "test_hil",
                       "test_real_clients", "test_real_clients_arming", "test_ardupilot_json")


def pytest_collection_modifyitems(config, items):
    for item in items:
        if item.module.__name__.rsplit(".", 1)[-1] in _ONE_WORKER_MODULES:
            item.add_marker(pytest.mark.xdist_group("one_worker"))
