# Pipelines chaining the tapas stages. Run from the repository root: make -C pipelines <target>.
# Each target's inputs are files, so a re-run redoes only what changed.

CARGO ?= cargo
ROOT := $(abspath ..)
TAPAS := $(ROOT)/target/release/tapas
OUT ?= $(ROOT)/pipelines/runs

.PHONY: demo build bench clean

# The main job. The simulate and analysis stages are not in the tool yet: until they are, the demo
# measures the engine on the paper's systems and writes the table to $(OUT)/bench.txt.
demo: $(OUT)/bench.txt
	@cat $(OUT)/bench.txt

build:
	cd $(ROOT) && $(CARGO) build --release

$(TAPAS): $(wildcard $(ROOT)/src/*.rs $(ROOT)/src/*/*.rs) $(ROOT)/Cargo.toml
	cd $(ROOT) && $(CARGO) build --release

$(OUT)/bench.txt: $(TAPAS)
	mkdir -p $(OUT)
	$(TAPAS) bench > $@.tmp && mv $@.tmp $@

bench: $(OUT)/bench.txt

clean:
	rm -rf $(OUT)
