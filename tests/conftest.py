"""Shared pytest fixtures: an in-process node graph on an isolated DDS domain."""
import itertools
import os

import pytest

_domain_offsets = itertools.count()


@pytest.fixture
def ros_graph():
    """An ``InProcessGraph`` on a domain id of its own; nodes are destroyed afterwards.

    Usage: ``node = ros_graph.add(SomeNode, parameter_overrides=[...])``.
    """
    from ecolc_system.graph import InProcessGraph, pick_domain_id

    graph = InProcessGraph(domain_id=pick_domain_id(next(_domain_offsets) * 7))
    try:
        yield graph
    finally:
        graph.shutdown()


@pytest.fixture
def run_dir(tmp_path):
    """A fresh folder for a run's generated SUMO files, bags and summary."""
    d = tmp_path / "run"
    d.mkdir()
    return d


def pytest_configure(config):
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
