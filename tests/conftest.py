import pytest


@pytest.fixture(scope="session")
def town():
    from idvs.sim.config import load_world_config
    from idvs.sim.town import build_town

    return build_town(load_world_config().town)


@pytest.fixture(scope="session")
def lanemap(town):
    from idvs.sim.world import lanemap_for

    return lanemap_for(town)


@pytest.fixture(scope="session")
def suites(town, lanemap):
    from idvs.sim.routegen import load_suite

    return {name: load_suite(town, lanemap, name) for name in ("town_long", "town_short", "adverse", "train")}
