# Pipelines chaining the tapas stages. Run from the repository root: make -C pipelines <target>.
# Every stage target depends on the files it reads, so editing a layer parameter re-runs only the stages
# downstream of the layer. Stored runs are re-analysed without re-simulating.

CARGO ?= cargo
ROOT := $(abspath ..)
TAPAS := $(ROOT)/target/release/tapas
OUT ?= $(ROOT)/pipelines/runs
JOBS ?= 2

# Layer of analysis. The paper's (Sec. III D) is D = 10, T = 3; the demo's columns (h = 15, 18, about 14 and
# 17 d tall) leave no bed beneath a layer 13 d down, so the demo measures 5 d below the surface (as the
# paper's Fig. 2 layer). Override with `make DEPTH=10`.
DEPTH ?= 5
THICKNESS ?= 3
MARGIN ?= 2
LAYER := D$(DEPTH)_T$(THICKNESS)_M$(MARGIN)

DEMO := $(OUT)/demo
STAMP := $(DEMO)/.stamps

.PHONY: demo build bench clean

# The main job: simulate the demo campaign, then every analysis stage over the whole tree.
demo: $(STAMP)/observables-$(LAYER)
	@echo "demo: campaign and analysis in $(DEMO) (layer $(LAYER))"

build: $(TAPAS)

$(TAPAS): $(wildcard $(ROOT)/src/*.rs $(ROOT)/src/*/*.rs) $(ROOT)/Cargo.toml
	cd $(ROOT) && $(CARGO) build --release

$(STAMP)/campaign: demo.toml $(TAPAS)
	mkdir -p $(STAMP)
	$(TAPAS) campaign --config demo.toml --out $(DEMO)/tree --jobs $(JOBS)
	touch $@

$(STAMP)/surface: $(STAMP)/campaign
	$(TAPAS) surface $(DEMO)/tree
	touch $@

$(STAMP)/stress: $(STAMP)/campaign
	$(TAPAS) stress $(DEMO)/tree
	touch $@

$(STAMP)/layer-$(LAYER): $(STAMP)/surface
	$(TAPAS) layer $(DEMO)/tree --depth $(DEPTH) --thickness $(THICKNESS) --wall-margin $(MARGIN)
	touch $@

$(STAMP)/voronoi-$(LAYER): $(STAMP)/layer-$(LAYER)
	$(TAPAS) voronoi $(DEMO)/tree --layer $(LAYER)
	touch $@

$(STAMP)/observables-$(LAYER): $(STAMP)/voronoi-$(LAYER) $(STAMP)/stress
	$(TAPAS) observables $(DEMO)/tree --layer $(LAYER)
	touch $@

$(OUT)/bench.txt: $(TAPAS)
	mkdir -p $(OUT)
	$(TAPAS) bench > $@.tmp && mv $@.tmp $@

bench: $(OUT)/bench.txt
	@cat $<

clean:
	rm -rf $(OUT)
