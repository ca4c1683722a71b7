# Two commands on a fresh machine: `make demo` and `make test`.
# Each does its own set-up (virtual environment, Python packages) and is
# idempotent: the package is reinstalled only when pyproject.toml, setup.py
# or a module that setup.py compiles (the corrector, with mypyc) changes.
PYTHON ?= python3.11
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed
# Headless OpenGL for the renderer (EGL + Mesa's software driver, llvmpipe), an
# X server for the window's tests (Xvfb) and a Japanese font for the plots' titles
# (a file named in kanji; matplotlib's own DejaVu Sans has no CJK): system packages,
# installed by `make demo`/`make test`/`make bench` when missing and run as root.
GL_PACKAGES := libegl1 libgl1 libegl-mesa0 libgl1-mesa-dri xvfb
FONT_PACKAGES := fonts-ipafont-gothic
JP_FONT := /usr/share/fonts/opentype/ipafont-gothic/ipagp.ttf
GLSTAMP := $(VENV)/.system-gl
PEERS_STAMP := $(VENV)/.peers-installed

.PHONY: demo test bench lint clean profiles

COMPILED := src/kitsuke/correction/paper.py src/kitsuke/correction/region.py

$(STAMP): pyproject.toml setup.py $(COMPILED)
	@command -v $(PYTHON) >/dev/null 2>&1 || { echo "kitsuke: $(PYTHON) not found; install Python 3.11 with its headers (e.g. apt-get install python3.11 python3.11-venv python3.11-dev gcc)"; exit 2; }
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[dev]'
	touch $(STAMP)

$(GLSTAMP): $(STAMP) Makefile
	@if /sbin/ldconfig -p | grep -q 'libEGL\.so\.1 ' && /sbin/ldconfig -p | grep -q 'libEGL_mesa\.so\.0 ' \
	    && ls /usr/lib/*/dri/swrast_dri.so >/dev/null 2>&1 && command -v Xvfb >/dev/null && [ -f $(JP_FONT) ]; then touch $@; \
	elif [ "$$(id -u)" = 0 ]; then \
	    DEBIAN_FRONTEND=noninteractive apt-get update -qq \
	    && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends $(GL_PACKAGES) $(FONT_PACKAGES) \
	    && touch $@; \
	else echo "kitsuke: headless OpenGL or the Japanese font missing; as root run: apt-get install -y $(GL_PACKAGES) $(FONT_PACKAGES)"; fi

# The shared photographs (beside the repository, as in CI) are dressed too when present.
PHOTOS := $(wildcard ../shared/data/images)
demo: $(STAMP) $(GLSTAMP)
	$(BIN)/kitsuke demo -o out/demo $(if $(PHOTOS),--photos $(PHOTOS))

# Two test processes (pytest-xdist): 1,289 tests in 262-425 s against 756 s in one, on a 2-core machine (stop 31; 1,507 in 470 s at stop 37).
test: $(STAMP) $(GLSTAMP)
	$(BIN)/python -m pytest -q -n 2

# The cloth peers (Newton Style3D, MuJoCo flex) are an optional extra: only
# `make bench` installs them, once per pyproject.toml change.
$(PEERS_STAMP): $(STAMP)
	$(BIN)/python -m pip install --quiet -e '.[dev,peers]'
	touch $(PEERS_STAMP)

bench: $(STAMP) $(GLSTAMP) $(PEERS_STAMP)
	$(BIN)/python benchmarks/bench_correction.py --out out/bench
	$(BIN)/python benchmarks/bench_render.py --out out/bench
	$(BIN)/python -m benchmarks.bench_cloth --out out/bench
	$(BIN)/python -m benchmarks.bench_reach --out out/bench
	$(BIN)/python -m benchmarks.bench_floor --out out/bench
	$(BIN)/python -m benchmarks.bench_acquisition --out out/bench
	$(BIN)/python -m benchmarks.bench_demo --out out/bench
	$(BIN)/python -m benchmarks.bench_live --out out/bench
	$(BIN)/python -m benchmarks.peers --seconds 3 --out out/bench/peers.json

# The shipped constraint profiles, acquired from the cloth (about 2 minutes each on 2 cores).
PROFILES := src/kitsuke/correction/data
profiles: $(STAMP)
	$(BIN)/kitsuke acquire --catalog src/kitsuke/cloth/data --body M -o $(PROFILES) --report out/profiles
	$(BIN)/kitsuke acquire --garment komon --body S,L -o $(PROFILES) --report out/profiles

lint: $(STAMP)
	$(BIN)/ruff check src tests benchmarks examples setup.py
	$(BIN)/python -m mypy src/kitsuke examples benchmarks

clean:
	rm -rf $(VENV) out build src/*.egg-info src/*.so src/kitsuke/correction/*.so src/kitsuke/correction/_build.json
