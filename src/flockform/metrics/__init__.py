"""What a run is measured by.

* :mod:`~flockform.metrics.formation` — distances, eq. 15's fitness, formed
  frames and the headline summary of every run;
* :mod:`~flockform.metrics.rings` — multi-circle formations;
* :mod:`~flockform.metrics.obstacles` — obstacle clearance and scaling.
"""
