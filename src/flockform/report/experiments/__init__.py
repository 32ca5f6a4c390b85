"""Paper experiments of the reproduction report; importing this package registers them.

One module per paper section. Each module registers its experiments with
:func:`flockform.report.registry.experiment`.
"""

from . import functions, polygon  # noqa: F401
