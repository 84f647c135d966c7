# soft_wetting: the two commands are `make demo` and `make test`; both set up .venv on first use.
SHELL := /bin/bash
VENV  := .venv
PY    := $(VENV)/bin/python
STAMP := $(VENV)/.installed
NP    ?= 2
PYTEST_FLAGS ?=

.PHONY: setup demo demo-stick-slip paper-figures test test-serial test-mpi test-slurm lint clean-venv

setup: $(STAMP)

$(STAMP): pyproject.toml scripts/find_python.sh
	@set -e; \
	if [ ! -x $(PY) ]; then \
	  base=$$(scripts/find_python.sh); \
	  echo "setup: creating $(VENV) with $$base"; \
	  "$$base" -m venv $(VENV); \
	fi; \
	$(PY) -m pip install -q --upgrade pip >/dev/null 2>&1 || echo "setup: pip upgrade skipped"; \
	echo "setup: installing soft_wetting[fenicsx,dev] (first time: a few minutes)"; \
	if ! $(PY) -m pip install -q --disable-pip-version-check -e '.[fenicsx,dev]' \
	    > $(VENV)/pip-install.log 2>&1; then \
	  grep -v "is ignored: it is neither a file nor a directory" $(VENV)/pip-install.log >&2; \
	  echo "setup: pip install failed (full log: $(VENV)/pip-install.log)" >&2; \
	  exit 1; \
	fi; \
	$(PY) -c "import soft_wetting._petsc, dolfinx; print('setup: dolfinx', dolfinx.__version__)"; \
	touch $(STAMP)

SW    := $(VENV)/bin/soft-wetting
MPI   := $(VENV)/bin/mpiexec
DEMO_SCENE := demos/scenes/demo.toml
DEMO_OUT   := results/demo
# the demo in a frame that travels with the meniscus, until its motion has settled (measured:
# 5.9τ, 119 steps, 27–55 s of run time on 2 ranks over two runs)
DEMO_SET   := --set frame.kind=translating --set time.stop_rule=settled --set time.end_time_over_tau=10

demo: setup
	$(SW) validate $(DEMO_SCENE) $(DEMO_SET)
	$(SW) analytic curve --scene $(DEMO_SCENE) --out $(DEMO_OUT)/analytic
	$(SW) analytic profile --scene $(DEMO_SCENE) --out $(DEMO_OUT)/analytic
	$(MPI) -n $(NP) $(SW) run $(DEMO_SCENE) $(DEMO_SET) --out $(DEMO_OUT)
	$(VENV)/bin/python demos/summarize.py $(DEMO_OUT)

# stick-slip on the demo tube fed from a compliant reservoir, until two cycles repeat
# (demos/scenes/stick_slip.toml; its wall time: docs/paper.md "Stick-slip")
SS_SCENE := demos/scenes/stick_slip.toml
SS_OUT   := results/demo_stick_slip

demo-stick-slip: setup
	$(SW) validate $(SS_SCENE)
	$(MPI) -n $(NP) $(SW) run $(SS_SCENE) --out $(SS_OUT)
	$(SW) analyse $(SS_OUT)/stick_slip-*
	$(PY) demos/paper/fig2_phi_vs_position.py $(SS_OUT)/stick_slip-* --out $(SS_OUT)/figures
	$(PY) demos/paper/fig3_phase_portraits.py $(SS_OUT)/stick_slip-* --out $(SS_OUT)/figures

# Figs. 2-4 from the nine Fig. 4 points on the reservoir-fed demo tube, as many points at a time
# as the sweep's [run] jobs (each until settled; a finished point is skipped, a stopped one
# continues). PF_SET passes overrides to every point, e.g.
# PF_SET="--set mesh.contact_line_size_over_ell=0.08"; at the paper's parameters (`sweep plan`:
# ≤ 3.4 h on 2 cores; its eight points took 1.95 h, docs/paper.md):
# make paper-figures PF_SWEEP=demos/sweeps/fig4_paper_channel.toml
PF_SWEEP ?= demos/sweeps/fig4_stick_slip.toml
PF_RUNS  := results/sweeps/$(basename $(notdir $(PF_SWEEP)))/runs
PF_OUT   ?= results/paper_figures/$(basename $(notdir $(PF_SWEEP)))
PF_SET   ?=

paper-figures: setup
	$(SW) sweep plan $(PF_SWEEP) $(PF_SET)
	$(SW) sweep run $(PF_SWEEP) $(PF_SET)
	$(SW) sweep status $(PF_SWEEP) $(PF_SET)
	$(PY) demos/paper/fig2_phi_vs_position.py $(PF_RUNS)/* --out $(PF_OUT)
	$(PY) demos/paper/fig3_phase_portraits.py $(PF_RUNS)/* --out $(PF_OUT)
	$(PY) demos/paper/fig4_phi_vs_speed.py $(PF_RUNS)/* --out $(PF_OUT)
	$(PY) demos/paper/fig4_phi_vs_speed.py $(PF_RUNS)/* --out $(PF_OUT)/phi_iso --measure phi_iso_deg

test: setup
	@$(MAKE) --no-print-directory test-serial test-mpi

test-serial: setup
	$(PY) -m pytest --durations=25 $(PYTEST_FLAGS)

test-mpi: setup
	$(VENV)/bin/mpiexec -n $(NP) $(PY) -m mpi4py -m pytest -m "not serial and not slow" -p no:cacheprovider $(PYTEST_FLAGS)

test-slurm: setup
	$(PY) -m pytest -rs tests/regression/test_slurm.py

lint: setup
	$(VENV)/bin/ruff check soft_wetting tests benchmarks demos

clean-venv:
	rm -rf $(VENV)
