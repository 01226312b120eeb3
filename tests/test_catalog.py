"""The light name registry (furutalab.catalog) agrees with the registries the heavy modules build."""

from furutalab import catalog


def test_controller_names_are_the_builders():
    from furutalab.control import controllers

    assert controllers.CONTROLLER_NAMES is catalog.CONTROLLER_NAMES


def test_rig_names_are_the_presets():
    from furutalab.plant.rig import DATA_PRESETS, RIG_PRESETS

    assert tuple(RIG_PRESETS) == catalog.RIG_NAMES
    assert tuple(DATA_PRESETS) == catalog.DATA_RIG_NAMES


def test_param_presets_experiments_layouts_precisions():
    from furutalab.codegen import PRECISIONS
    from furutalab.ident.quarc import LAYOUTS
    from furutalab.paper.experiments import EXPERIMENTS
    from furutalab.plant.params import PRESETS

    assert tuple(PRESETS) == catalog.PARAM_PRESETS
    assert sorted(EXPERIMENTS) == sorted(catalog.EXPERIMENT_NAMES)
    assert tuple(LAYOUTS) == catalog.QUARC_KINDS
    assert tuple(PRECISIONS) == catalog.PRECISIONS
