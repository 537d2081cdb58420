"""Pure math with no knowledge of specs or files: differentiation matrices
(:mod:`.diffmat`), linear models and the augmented system (:mod:`.model`), reference paths
(:mod:`.reference`), frames (:mod:`.frames`) and the quintic Hermite interpolation of
setpoints (:mod:`.hermite`)."""
