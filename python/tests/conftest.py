"""Paths the tests need, from the environment ctest sets
(python/CMakeLists.txt). A test whose tool is not built is skipped."""

import os
import subprocess

import pytest


def _tool(var):
    path = os.environ.get(var)
    if not path:
        pytest.skip(f"{var} not set (the tool is not built)")
    return path


@pytest.fixture
def seq_tool():
    return _tool("QMCGI_TEST_SEQ")


@pytest.fixture
def render_tool():
    return _tool("QMCGI_TEST_RENDER")


@pytest.fixture
def layout_tool():
    return _tool("QMCGI_TEST_LAYOUT")


@pytest.fixture
def source_dir():
    return _tool("QMCGI_TEST_SOURCE_DIR")


def run(cmd):
    """stdout of cmd, which must succeed. The environment is passed
    without LD_PRELOAD: the tools are linked with the sanitizers
    themselves when the library is."""
    env = dict(os.environ)
    env.pop("LD_PRELOAD", None)
    return subprocess.run(cmd, check=True, capture_output=True, text=True,
                          env=env).stdout
