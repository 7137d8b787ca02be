"""The paper's reproduction as an application of the workbench (``cosim report paper``,
``cosim calibrate``).

One module per job, imported in this order (each only imports those above it):

- :mod:`.reference`: the paper's printed numbers and our thresholds, each with its source;
- :mod:`.formatting`: how numbers print in paper.md;
- :mod:`.calibration`: the F/T calibration procedure in co-simulation and the paper's
  calibration files (making them, reading their metadata);
- :mod:`.runs`: running the paper scenarios through :mod:`cosim.studies.batch`;
- :mod:`.checks`: the shape checks and the magnitude comparisons with the paper;
- :mod:`.speed`: the speed benchmark run, repeated alone;
- :mod:`.figures`: the PNG analogues of the paper's figures;
- :mod:`.markdown`: paper.md;
- :mod:`.report`: :func:`~.report.report_paper`, which runs all of the above.

Nothing is imported here, so that ``cosim calibrate`` does not load matplotlib.
"""
