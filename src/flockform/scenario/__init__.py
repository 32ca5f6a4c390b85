"""Scenarios: the TOML config, the built-in scenarios and the run of a scenario.

* :mod:`~flockform.scenario.config` — the validated scenario configuration;
* :mod:`~flockform.scenario.builtin` — the built-in scenarios, by name;
* :mod:`~flockform.scenario.extension` — the :class:`Extension` base class a
  feature implements to plug into :func:`~flockform.scenario.runner.run_scenario`;
* :mod:`~flockform.scenario.features` — the features (obstacles and scaling,
  rings) and the registry of their extensions;
* :mod:`~flockform.scenario.runner` — :func:`run_scenario`.
"""
