"""Helpers shared by the tests (importable as ``support`` through pytest's ``pythonpath``).

- :mod:`support.paper`: the repository paths and the paper's case (waypoints, speeds, weights)
- :mod:`support.systems`: random stable linear systems
- :mod:`support.truth`: the independent exact-ZOH transcription of the tracking problem
- :mod:`support.cli`: the one way tests run the command line (in-process or as a process)
- :mod:`support.export`, :mod:`support.limits`, :mod:`support.verify`: spec texts and compiles
- :mod:`support.fuzz`: spec mutations and the properties every compile must have
- :mod:`support.finegrid`: an independent hard-limit QP on a finer grid (first-order hold)
"""
