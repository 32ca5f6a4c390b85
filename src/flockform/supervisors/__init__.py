"""Discrete logic run before every step of eq. 3.

* :mod:`~flockform.supervisors.base` — the supervisor protocol;
* :mod:`~flockform.supervisors.failures` — agent failures (Assumption 3);
* :mod:`~flockform.supervisors.scaling` — formation size scaling (Sec. II-D);
* :mod:`~flockform.supervisors.rings` — the switching events of eq. 10.
"""
