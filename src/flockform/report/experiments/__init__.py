"""Paper experiments of the reproduction report; importing this package registers them.

One module per paper section. Each module registers its experiments with
:func:`flockform.report.registry.experiment`; an experiment whose feature is
missing from the build is listed as "not available in this build".
"""

from . import authors, functions, optimisation, polygon, obstacles, rings  # noqa: F401
