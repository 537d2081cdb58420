# gltrack: two commands on a fresh machine
#   make compile   set up .venv, install gltrack, compile every specs/*.yaml into out/
#   make test      set up .venv with the test extras, run the test suite
#   make fuzz      the fuzz and kill tests with many more cases (GLTRACK_FUZZ_EXAMPLES, GLTRACK_KILL_ROUNDS)
#   make programs  compile only the specs that changed into out/<name>/, then gate all with gltrack check
#   make bench     benchmark the solvers (banded, sparse, CVXPY+Clarabel) and whole `gltrack compile` runs: prints a table, writes out/bench.json
PYTHON ?= python3
VENV   ?= .venv
BIN    := $(VENV)/bin
OUT    ?= out
SPECS  := $(wildcard specs/*.yaml)

.PHONY: compile test fuzz bench clean venv programs

# make programs: one stamp per spec, OUT/<name>/report.json (written last-and-atomically with the
# whole folder), rebuilt when its spec, the gltrack sources or the installation change; -j safe.
# A spec's `name:` must equal its file name.  A limit violation (exit 1) still writes the folder:
# the check step is the gate.  Override GLTRACK/CHECK/SPECDIR to run it elsewhere.
SPECDIR  ?= specs
GLTRACK  ?= $(BIN)/gltrack
CHECK    ?= $(GLTRACK) check
PROGRAMS := $(patsubst $(SPECDIR)/%.yaml,$(OUT)/%/report.json,$(wildcard $(SPECDIR)/*.yaml))
GLTRACK_SOURCES := $(wildcard gltrack/*.py gltrack/*/*.py)

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade pip

$(VENV)/.installed: pyproject.toml | $(BIN)/python
	$(BIN)/python -m pip install -q -e .
	touch $@

# the test and bench installs include gltrack itself; they create .installed when missing but
# never make it newer (it is a prerequisite of every program: touching it rebuilds them all)
$(VENV)/.installed-test: pyproject.toml | $(BIN)/python
	$(BIN)/python -m pip install -q -e '.[test]'
	touch $@
	test -f $(VENV)/.installed || touch $(VENV)/.installed

venv: $(VENV)/.installed

$(VENV)/.installed-bench: pyproject.toml | $(BIN)/python
	$(BIN)/python -m pip install -q -e '.[bench]'
	touch $@
	test -f $(VENV)/.installed || touch $(VENV)/.installed

bench: $(VENV)/.installed-bench
	OPENBLAS_NUM_THREADS=1 $(BIN)/python bench/bench.py $(BENCH_ARGS)

compile: $(VENV)/.installed
	$(BIN)/gltrack compile $(SPECS) --out $(OUT)

programs: $(PROGRAMS)
	@rc=0; for d in $(patsubst %/report.json,%,$(PROGRAMS)); do \
	  echo "gltrack check $$d"; $(CHECK) $$d || rc=1; done; exit $$rc

$(OUT)/%/report.json: $(SPECDIR)/%.yaml $(GLTRACK_SOURCES) $(VENV)/.installed
	@echo "gltrack compile $<"
	@rc=0; $(GLTRACK) compile $< --out $(OUT) --quiet || rc=$$?; \
	if [ $$rc -gt 1 ]; then exit $$rc; fi; \
	if [ ! -f $@ ] && [ $$rc -eq 1 ]; then \
	  echo "$<: gltrack compile exited 1 and wrote nothing: the limits cannot be met (the line above says which)" >&2; \
	  exit 1; fi; \
	test -f $@ || { echo "$<: compiled, but not into $(OUT)/$*/: make programs needs the spec's name: to equal its file name ($*)" >&2; exit 2; }

test: $(VENV)/.installed-test
	$(BIN)/python -m pytest

# bad input never crashes, kills never leave a partial set: the same properties, many more cases
FUZZ_EXAMPLES ?= 2000
KILL_ROUNDS   ?= 200
fuzz: $(VENV)/.installed-test
	GLTRACK_FUZZ_EXAMPLES=$(FUZZ_EXAMPLES) GLTRACK_KILL_ROUNDS=$(KILL_ROUNDS) \
	  $(BIN)/python -m pytest tests/cli/test_fuzz.py tests/io/test_faults.py --hypothesis-show-statistics

clean:
	rm -rf $(OUT) $(VENV)
