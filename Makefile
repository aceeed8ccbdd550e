# Two commands: `make test` and `make demo` (see README.md). Both install the
# Debian packages statlin needs, configure CMake (Release) into build/ and build.
BUILD ?= build
JOBS ?= $(shell nproc)
STATLIN := $(BUILD)/bin/statlin

.PHONY: all deps configure build test sanitize demo bench paper format clean

all: build

deps:
	./scripts/install-deps.sh

configure: deps
	cmake -S . -B $(BUILD) -DCMAKE_BUILD_TYPE=Release

build: configure
	cmake --build $(BUILD) -j $(JOBS)

test: build
	cd $(BUILD) && ctest --output-on-failure -j $(JOBS)

# The unit and command-line tests, and the replay of every fuzz input
# (tests/fuzz/), built with AddressSanitizer and
# UndefinedBehaviorSanitizer, in a folder of their own (build-sanitize/): any
# report fails its test (but the system libraries' own leaks listed in
# tests/sanitizer/lsan.supp).
SANITIZE_BUILD ?= build-sanitize
sanitize: deps
	cmake -S . -B $(SANITIZE_BUILD) -DCMAKE_BUILD_TYPE=Release -DSTATLIN_SANITIZE=address,undefined \
	  -DSTATLIN_BUILD_PYTHON=OFF -DSTATLIN_BUILD_BENCHMARKS=OFF -DSTATLIN_MPI=OFF
	cmake --build $(SANITIZE_BUILD) -j $(JOBS) --target statlin statlin_unit_tests statlin_cli_tests \
	  fuzz_replay_config fuzz_replay_control_csv fuzz_replay_solution fuzz_replay_continuation
	cd $(SANITIZE_BUILD) && LSAN_OPTIONS=suppressions=$(CURDIR)/tests/sanitizer/lsan.supp:print_suppressions=0 \
	  ctest --output-on-failure -j $(JOBS) -L 'unit|cli|fuzz-replay'

demo: build
	./scripts/demo.sh $(STATLIN)

# Every table and figure of the paper into paper/out/; its report, table and three
# figures copied to paper/results/ (the committed copy).
paper: build
	STATLIN_BIN=$(STATLIN) STATLIN_PYTHONPATH=$(BUILD)/python /usr/bin/python3 paper/make_paper.py --results paper/results

bench: build
	./scripts/run-benchmarks.sh $(BUILD)

format:
	clang-format -i $$(git ls-files '*.hpp' '*.cpp')

clean:
	rm -rf $(BUILD)
