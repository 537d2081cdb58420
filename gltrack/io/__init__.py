"""Files: exact text formats (:mod:`.text`), atomic output folders (:mod:`.atomic`) and the
reader of a written output folder (:mod:`.outdir`)."""
