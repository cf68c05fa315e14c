"""Fixtures shared by several test modules."""
import pytest


@pytest.fixture(scope="module")
def module_glass_cache(tmp_path_factory):
    """One glass cache (SPH_GLASS_CACHE) for a test module: the glasses its scenes need are relaxed
    once per module, in a temporary folder."""
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("SPH_GLASS_CACHE", str(tmp_path_factory.mktemp("glasses")))
        yield
