"""Checking what was written: simulators (:mod:`.simulate`, :mod:`.mjsim`), input-shaping
baselines (:mod:`.shaping`), ``gltrack verify`` (:mod:`.run`), ``gltrack evaluate``
(:mod:`.evaluate`) and the deployment gate ``gltrack check`` (:mod:`.gate`)."""
