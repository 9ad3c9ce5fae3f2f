# Pipelines chaining the tapas stages. Run from the repository root: make -C pipelines <target>.
#
#   make -C pipelines demo            the demo campaign → every stage → ensemble → figures → report (main job)
#   make -C pipelines findings        the findings campaign (≈ 1.5–2 h on 2 cores) and its report
#   make -C pipelines paper -j 16     the paper-scale campaign (paper.toml), realizations in parallel
#   make -C pipelines sample          re-analyse the committed sample campaign in data/ (no simulation)
#   make -C pipelines bench           engine and analysis-chain benchmarks
#   make -C pipelines bench-lammps    side by side with LAMMPS (installs Debian's lammps if missing)
#
# Every stage is a target whose inputs are files of one run (or, for ensemble and plot, of the tree), so
# `make -j N` runs N realizations at once, and a changed layer (LAYER=D12_T3_M2) re-runs only the layer
# and what depends on it: stored runs are re-analysed without re-simulating.

CARGO ?= cargo
ROOT := $(abspath ..)
# The optimised dev build (opt-level 3, the build `cargo test` makes, so no second build of the
# dependencies); it lands where cargo puts it (CARGO_TARGET_DIR when set). Measured as fast as a fat-LTO
# release build on the engine benchmark (docs/performance.md).
TARGET_DIR := $(or $(CARGO_TARGET_DIR),$(ROOT)/target)
TAPAS := $(TARGET_DIR)/debug/tapas
OUT ?= $(ROOT)/pipelines/runs
# Jobs (realizations, then per-run stages) at a time: all cores unless `make -j N` or JOBS=N says otherwise.
JOBS ?= $(shell nproc 2>/dev/null || echo 2)

.PHONY: demo findings findings-development findings-docs paper sample campaign analysis build bench bench-lammps bench-sizes clean
.DELETE_ON_ERROR:

# ---- what to run --------------------------------------------------------------------------------------
# The demo's columns (h = 15, 18; about 14 and 17 d tall) leave no bed beneath the paper's 10 d + 3 d layer,
# so the demo measures means 5 d below the surface (as the paper's Fig. 2 layer) and fluctuations in a
# 3 d + 8 d layer. The paper-scale target uses the paper's layers (Sec. III D): D = 10, T = 3 and T = 15.
demo:
	$(MAKE) -j$(JOBS) campaign CAMPAIGN=demo.toml NAME=demo LAYER=D5_T3_M2 FLAYER=D3_T8_M2 K_AVG=4 \
	  EXTRA_LAYERS=D5_T3_M2_flat

# The findings' confirmation campaign (findings.toml, about 1.5 h on 2 cores): the paper's layers, the
# thickness sweep of F7 centred where the 15 d layer is (17.5 d below the surface, so thickness is told
# from depth) and the flat layer of F8, then the report. `findings-docs` copies its report, figures and
# campaign tables into docs/findings/. The rules' development campaign is findings-development.toml
# (`make findings-development`).
# Every layer keeps its grains 2 d above the base (_B2), as 2 d from the walls.
FINDINGS_LAYERS := D17_T1_M2_B2 D16_T3_M2_B2 D15_T5_M2_B2 D13_T9_M2_B2 D10_T3_M2_B2_flat
findings:
	$(MAKE) -j$(JOBS) campaign CAMPAIGN=findings.toml NAME=findings LAYER=D10_T3_M2_B2 FLAYER=D10_T15_M2_B2 \
	  K_AVG=16 EXTRA_LAYERS="$(FINDINGS_LAYERS)"

findings-development:
	$(MAKE) -j$(JOBS) campaign CAMPAIGN=findings-development.toml NAME=findings-development LAYER=D10_T3_M2_B2 \
	  FLAYER=D10_T15_M2_B2 K_AVG=5 EXTRA_LAYERS="D10_T1_M2_B2 D10_T2_M2_B2 D10_T5_M2_B2 D10_T8_M2_B2 D10_T3_M2_B2_flat"

FINDINGS_FIGS := $(OUT)/findings/figures-D10_T3_M2_B2-D10_T15_M2_B2
findings-docs:
	mkdir -p $(ROOT)/docs/findings/figures $(ROOT)/docs/findings/tables
	rm -f $(ROOT)/docs/findings/figures/*
	cp $(FINDINGS_FIGS)/*.svg $(ROOT)/docs/findings/figures/
	cp $(OUT)/findings/tree/*.parquet $(OUT)/findings/tree/*.txt $(ROOT)/docs/findings/tables/
	$(TAPAS) report $(OUT)/findings/tree --layer D10_T3_M2_B2 --fluct-layer D10_T15_M2_B2 --k-avg 16 \
	  --figures $(ROOT)/docs/findings/figures --out $(ROOT)/docs/findings
	rm -f $(ROOT)/docs/findings/figures/*.png

# The paper's layers and K_avg are tapas's defaults (`tapas defaults`).
paper:
	$(MAKE) -j$(JOBS) campaign CAMPAIGN=paper.toml NAME=paper

# The committed sample (made by `make sample-make`, see data/README.md): analysis and figures only.
# It is copied first, so the derived files land in $(OUT), not in the repository.
sample: $(TAPAS)
	mkdir -p $(OUT)/sample
	test -d $(OUT)/sample/tree || cp -r $(ROOT)/data/sample/tree $(OUT)/sample/tree
	$(MAKE) -j$(JOBS) analysis NAME=sample LAYER=D5_T3_M2 FLAYER=D3_T8_M2 K_AVG=4

# ---- one campaign -------------------------------------------------------------------------------------
CAMPAIGN ?= demo.toml
NAME ?= demo
TREE ?= $(OUT)/$(NAME)/tree
# Figures per pair of layers, so switching layers back and forth never shows stale figures.
FIGURES ?= $(OUT)/$(NAME)/figures-$(LAYER)-$(FLAYER)
# Layers by their tapas names, D<depth>_T<thickness>_M<wall margin>[_B<base margin>][_flat] (all in d):
# LAYER the means', FLAYER the fluctuations'. Their defaults and K_AVG's are tapas's own, included from
# `tapas defaults` (made after the build; make re-reads this file then).
DEFAULTS_MK := $(TARGET_DIR)/tapas-defaults.mk
ifneq ($(MAKECMDGOALS),clean)
-include $(DEFAULTS_MK)
endif
$(DEFAULTS_MK): $(TAPAS)
	$(TAPAS) defaults > $@.tmp && mv $@.tmp $@

# Further layers for the report (the thickness sweep of F7, the flat layer of F8), e.g. D10_T1_M2 D10_T3_M2_flat.
EXTRA_LAYERS ?=
LAYERS := $(sort $(LAYER) $(FLAYER) $(EXTRA_LAYERS))

build: $(TAPAS)

$(TAPAS): $(wildcard $(ROOT)/src/*.rs $(ROOT)/src/*/*.rs $(ROOT)/src/*/*/*.rs) $(ROOT)/Cargo.toml
	cd $(ROOT) && $(CARGO) build

# Runs of the campaign, listed by tapas itself (after the build: hence the recursive make).
campaign: $(TAPAS)
	$(MAKE) analysis RUNS="$$($(TAPAS) campaign --config $(CAMPAIGN) --out $(TREE) --list | tr '\n' ' ')"

RUNS ?= $(patsubst $(TREE)/%/taps.parquet,%,$(shell find $(TREE) -name taps.parquet 2>/dev/null))
RUN_DIRS := $(addprefix $(TREE)/,$(RUNS))
# Every per-run file is named here, so none is an intermediate that make would delete or skip.
PER_RUN := taps surface stress $(foreach l,$(LAYERS),layer_$(l) voronoi_$(l) observables_$(l))
RUN_FILES := $(foreach d,$(RUN_DIRS),$(foreach f,$(PER_RUN),$(d)/$(f).parquet))
ENSEMBLES := $(foreach l,$(LAYERS),$(TREE)/ensemble_$(l).parquet)

analysis: $(RUN_FILES) $(FIGURES)/report.html

# One realization: resumable (a killed run continues from its checkpoint when make is re-run).
$(TREE)/%/taps.parquet: | $(TAPAS)
	$(TAPAS) campaign --config $(CAMPAIGN) --out $(TREE) --only $* --jobs 1

$(TREE)/%/surface.parquet: $(TREE)/%/taps.parquet
	$(TAPAS) surface $(TREE)/$*

$(TREE)/%/stress.parquet: $(TREE)/%/taps.parquet
	$(TAPAS) stress $(TREE)/$*

# Layer files carry their parameters in their names (D…_T…_M…[_B…][_flat]), so several definitions live side
# by side; one set of rules per layer, whose parameters tapas reads back from the name (`--from-name`).
define LAYER_RULES
$(TREE)/%/layer_$(1).parquet: $(TREE)/%/surface.parquet
	$(TAPAS) layer $(TREE)/$$* --from-name $(1)

$(TREE)/%/voronoi_$(1).parquet: $(TREE)/%/layer_$(1).parquet
	$(TAPAS) voronoi $(TREE)/$$* --layer $(1)

$(TREE)/%/observables_$(1).parquet: $(TREE)/%/voronoi_$(1).parquet $(TREE)/%/stress.parquet
	$(TAPAS) observables $(TREE)/$$* --layer $(1)
endef
$(foreach l,$(LAYERS),$(eval $(call LAYER_RULES,$(l))))

$(TREE)/ensemble_%.parquet: $(foreach d,$(RUN_DIRS),$(d)/observables_%.parquet)
	$(TAPAS) ensemble $(TREE) --layer $* --k-avg $(K_AVG) > $(TREE)/ensemble_$*.txt
	@cat $(TREE)/ensemble_$*.txt

$(FIGURES)/.done: $(ENSEMBLES)
	$(TAPAS) plot $(TREE) --layer $(LAYER) --fluct-layer $(FLAYER) --out $(FIGURES)
	touch $@
	@echo "figures in $(FIGURES)"

# The paper's findings measured (report.md, report.html next to the figures); reads every layer's tables.
$(FIGURES)/report.html: $(FIGURES)/.done
	$(TAPAS) report $(TREE) --layer $(LAYER) --fluct-layer $(FLAYER) --k-avg $(K_AVG) --figures $(FIGURES)
	@echo "report: $(FIGURES)/report.html"

# ---- benchmarks ---------------------------------------------------------------------------------------
$(OUT)/bench.txt: $(TAPAS)
	mkdir -p $(OUT)
	$(TAPAS) bench > $@.tmp && mv $@.tmp $@
	$(TAPAS) bench-chain --dir $(OUT)/bench-chain >> $@.tmp2 && cat $@.tmp2 >> $@ && rm $@.tmp2

bench: $(OUT)/bench.txt
	@cat $<

# Side by side with LAMMPS on the same model and pack (docs/performance.md; about 20 minutes on 2 cores).
# Debian's `lammps` is installed first when $(LMP) is not on the PATH (as root, or through sudo).
LMP ?= lmp
$(OUT)/bench-lammps.md: $(TAPAS)
	mkdir -p $(OUT)
	@command -v $(LMP) >/dev/null 2>&1 || { \
	  echo "$(LMP) not found: installing Debian's lammps"; \
	  if [ "$$(id -u)" = 0 ]; then SUDO=; else SUDO=sudo; fi; \
	  $$SUDO apt-get update -q && $$SUDO env DEBIAN_FRONTEND=noninteractive apt-get install -y -q lammps; }
	$(TAPAS) bench-lammps --lmp $(LMP) --dir $(OUT)/bench-lammps --out $@

bench-lammps: $(OUT)/bench-lammps.md
	@cat $<

# Speed against size: N = 546 to 38 376, tapas on 1 and 2 threads and LAMMPS, 3 repetitions (docs/performance.md;
# the packs are made once, about 10 minutes, then each repetition takes about 5).
$(OUT)/bench-sizes.md: $(TAPAS)
	mkdir -p $(OUT)
	$(TAPAS) bench-sizes --lmp $(LMP) --dir $(OUT)/bench-sizes --out $@

bench-sizes: $(OUT)/bench-sizes.md
	@cat $<

clean:
	rm -rf $(OUT)
