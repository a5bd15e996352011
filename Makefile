# The user's entry points (DESIGN.md). Every target sets up .venv first when needed.
SHELL := /bin/bash
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed
DATASET ?= datasets/leonardo_button_press
NAME = $(notdir $(patsubst %/,%,$(DATASET)))
export HF_DATASETS_DISABLE_PROGRESS_BARS := 1
export TOKENIZERS_PARALLELISM := false

SKILL ?= artifacts/leonardo_button_press
OBJECT ?= -0.06 0.145 0.0925
PLAN ?=

REPO_ID ?=

# make import CAPTURE="a.bvh b.bvh" OUT=datasets/mine [OBJECT="x y z" | OBJECTS=objects.csv] [MAPPING=...] [MEASURED="a.sky b.sky"] [TASK=...]
CAPTURE ?= tests/data/capture/cmu_pirouette_head.bvh
OUT ?= build/imported
OBJECTS ?=
MAPPING ?=
MEASURED ?=
TASK ?= demonstration

.PHONY: publish setup learn plan test test-fast data validate bench import import-real doctor clean

setup: $(STAMP)

$(STAMP): pyproject.toml
	@base=$$(scripts/find_python.sh) || exit 1; \
	echo "setup: building $(VENV) with $$base (once; later runs reuse it)"; \
	[ -x $(PY) ] || $$base -m venv $(VENV) || exit 1; \
	$(PY) -m pip install -q --disable-pip-version-check uv || exit 1; \
	$(VENV)/bin/uv pip install -q --compile-bytecode --python $(PY) -e '.[dev]' || exit 1
	@touch $(STAMP)

learn: $(STAMP)
	$(PY) -m pipelines.learn $(DATASET)

plan: $(STAMP)
	$(PY) -m pipelines.plan $(SKILL) --object $(OBJECT) $(if $(PLAN),--plan $(PLAN),)

publish: $(STAMP)
	$(PY) -m pipelines.publish $(DATASET) --repo-id "$(REPO_ID)" $(if $(DRY_RUN),--dry-run,)

test: $(STAMP)
	$(PY) -m pytest -q

test-fast: $(STAMP)
	$(PY) -m pytest -q -m "not slow"

data: $(STAMP)
	$(PY) -m demogen.build --out datasets

validate: $(STAMP)
	$(PY) -m schemas.validate $(DATASET)

bench: $(STAMP)
	$(PY) -m bench

import: $(STAMP)
	$(PY) -m pipelines.import_capture $(CAPTURE) --out $(OUT) --task "$(TASK)" \
		$(if $(OBJECTS),--objects $(OBJECTS),--object $(OBJECT)) $(if $(MAPPING),--mapping $(MAPPING),) $(if $(MEASURED),--measured $(MEASURED),)

import-real: $(STAMP)
	$(PY) -m pipelines.import_tracked ../shared/real/reach_to_grasp --out build/reach_to_grasp

doctor: $(STAMP)
	@for d in datasets/*/; do [ -f $$d/meta/info.json ] && $(VENV)/bin/lerobot-doctor $$d; done

clean:
	rm -rf artifacts build
