# pyproject's dependency ranges, tried at both ends. `make test` (and .ci/run) installs the
# versions in requirements/test.txt; a user's `pip install batchrender` gets whatever the
# ranges allow. Each job here installs the package and its test extra at one end of the
# ranges — the lowest version each direct dependency allows (uv's lowest-direct), or the
# newest available — and runs `make test` on that venv (INSTALL= : no lock install).
# Weekly too, so a new release that breaks the newest end shows before a user meets it.
name: dependency ranges

on:
  push:
  pull_request:
  schedule:
    - cron: "23 4 * * 1"
  workflow_dispatch:

permissions:
  contents: read

jobs:
  suite:
    name: ${{ matrix.resolution }} versions
    runs-on: ubuntu-latest
    timeout-minutes: 60
    strategy:
      fail-fast: false  # the two ends fail for different reasons: report both
      matrix:
        resolution: ["lowest-direct", "highest"]
    steps:
      - uses: actions/checkout@v4
      - uses: actions/setup-python@v5
        with:
          python-version: "3.11"
      - name: OpenGL without a GPU (EGL + Mesa llvmpipe)
        run: sudo apt-get update && sudo apt-get install -y libegl1 libgl1-mesa-dri
      - name: uv, pinned with hashes (the tool `make lock` uses)
        run: python -m pip install --require-hashes -r requirements/lock-tool.txt
      - name: A venv at the ${{ matrix.resolution }} versions the ranges allow
        run: >-
          python -m venv .venv &&
          uv pip install --python .venv/bin/python
          --resolution ${{ matrix.resolution }} -e '.[test]'
      - name: What was installed
        run: uv pip freeze --python .venv/bin/python
      - name: make test on that venv
        run: make test INSTALL=
        env:
          CI: "true"
