"""Compiling a spec: the orchestration (:mod:`.compiler`), the one writer of ``report.json``
(:mod:`.report`), the standard output files (:mod:`.outputs`) and one spec from file to
folder (:mod:`.batch`)."""
