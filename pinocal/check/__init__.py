"""Is a calibration still good? ``pinocal check`` as a library.

- :mod:`pinocal.check.folder`: the calibrated arm of a ``calibrate`` output folder (robot, error
  model, parameters, their covariance, the noise);
- :mod:`pinocal.check.band`: the nuisance-only re-fit of new data with the calibrated robot held
  fixed, each pose's error against the band the calibration predicts, and the chi-square test;
- :mod:`pinocal.check.drift`: the score (Lagrange multiplier) test of each parameter group;
- :mod:`pinocal.check.log`: the check log ``checks.jsonl``;
- :mod:`pinocal.check.job`: the job (:func:`check`, :func:`check_files`) over frozen options,
  with one frozen result;
- :mod:`pinocal.check.plan`: a short check set most sensitive to the likely drifts.
"""
