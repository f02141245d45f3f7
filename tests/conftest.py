"""Shared fixtures."""
import pytest


@pytest.fixture(scope="session")
def built_fmus(tmp_path_factory):
    """Folder holding GGNavigator.fmu and GGTruth.fmu, built once per test session."""
    from ggins.fmubuild import build_fmus

    out = tmp_path_factory.mktemp("fmu")
    build_fmus(out)
    return out
