"""Spec files: located errors and strict base types (:mod:`.located`), the bounded YAML
reader (:mod:`.yamlio`) and expression evaluator (:mod:`.expr`), the format as pydantic
models (:mod:`.schema`) and the spec turned into a tracking problem (:mod:`.build`)."""
