"""Plots (:mod:`.plots`, matplotlib imported only when drawing) and the self-contained
``report.html`` (:mod:`.html`)."""
