"""Controller-ready outputs (the spec's ``export:`` block).

:func:`prepare_export` resamples the solution to the controller cycle
(:mod:`gltrack.export.resample`), checks the limits on the resampled stream and records the
export in the report; :func:`export_files` renders each requested format with its one
writer:

========== ================================================ ==============================
format     file(s)                                          writer
========== ================================================ ==============================
csv        ``setpoints.csv``                                :mod:`gltrack.export.csvfmt`
json       ``setpoints.json``                               :mod:`gltrack.export.jsonfmt`
cam        ``cam.csv``                                      :mod:`gltrack.export.cam`
ros2       ``joint_trajectory.yaml``,                       :mod:`gltrack.export.ros2`
           ``multi_dof_trajectory.yaml``
urscript   ``program.script``                               :mod:`gltrack.export.urscript`
========== ================================================ ==============================

Without an ``export`` block nothing here runs and the outputs are the standard ones.
The pipeline lives in :mod:`gltrack.export.pipeline`, the resolved settings in
:mod:`gltrack.export.plan` and the resampling in :mod:`gltrack.export.resample`; the
``export:`` block itself is part of the spec format (:mod:`gltrack.spec.schema`).
"""
