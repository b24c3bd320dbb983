# `make run`: the main job on the embedded default; `make test`: the test suite.
# Both create .venv and install mosab into it once; later calls skip the install
# unless pyproject.toml changed.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed

.PHONY: run test bench world clean

$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet -e ".[test,parallel,slurm,sb3]"
	touch $(STAMP)

# the quickstart of the shipped agents (checkpoints/): Ours and Map-only evaluated beside
# SGoLAM and the oracle on 60 unseen apartments, k = 1-6, two jobs at a time, the report
run: $(STAMP)
	$(BIN)/mosab -m +ablation=ours,map_only,sgolam,oracle preset=shipped hydra/launcher=parallel
	@echo "report: reports/quickstart/report.md"

world: $(STAMP)
	$(BIN)/mosab show world

# one worker per core, each test file on one worker (module fixtures are built once)
test: $(STAMP)
	$(BIN)/python -m pytest -q -n auto --dist loadfile

bench: $(STAMP)
	$(BIN)/mosab bench world

clean:
	rm -rf $(VENV) runs multirun outputs .pytest_cache
