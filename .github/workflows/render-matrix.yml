# The resolution matrix: every scene rendered at every size, one job per size, then one
# gather job that checks that every body measures the same at all of them (README: "The
# resolution matrix"). Each render job writes out/<scene>/<W>x<H>.png and .json (the frame
# and its measures; each frame is checked on its own there already) and uploads out/; the
# gather job downloads every job's out/ into one folder and runs `batchrender check`, which
# needs no OpenGL (it only reads files). One more job renders every size in one process:
# a mistake that carries over from one size to the next (a viewport or an aspect left from
# the previous frame) can only show where one renderer draws several sizes.
name: render matrix

on:
  push:
  pull_request:
  workflow_dispatch:

permissions:
  contents: read

jobs:
  render:
    name: render ${{ matrix.size }}
    runs-on: ubuntu-latest
    timeout-minutes: 20
    strategy:
      fail-fast: false  # one size failing must not cancel the others: gather reports all
      matrix:
        # the shipped scenes' sizes (tests/test_workflow.py checks they are all here)
        size: ["640x480", "800x800", "1280x720", "1080x1920", "1920x1080"]
    steps:
      - uses: actions/checkout@v4
      - uses: actions/setup-python@v5
        with:
          python-version: "3.11"
      - name: OpenGL without a GPU (EGL + Mesa llvmpipe)
        run: sudo apt-get update && sudo apt-get install -y libegl1 libgl1-mesa-dri
      - name: Install batchrender
        run: python -m pip install .
      - name: Render every scene at ${{ matrix.size }}
        run: batchrender --out out --size ${{ matrix.size }} scenes/*.json
      - name: Upload frames and measures
        if: ${{ !cancelled() }}
        uses: actions/upload-artifact@v4
        with:
          name: frames-${{ matrix.size }}
          path: out/
          if-no-files-found: error
          retention-days: 7

  sequence:
    name: every size in one process
    runs-on: ubuntu-latest
    timeout-minutes: 20
    steps:
      - uses: actions/checkout@v4
      - uses: actions/setup-python@v5
        with:
          python-version: "3.11"
      - name: OpenGL without a GPU (EGL + Mesa llvmpipe)
        run: sudo apt-get update && sudo apt-get install -y libegl1 libgl1-mesa-dri
      - name: Install batchrender
        run: python -m pip install .
      - name: Render every scene at every matrix size, one after the other
        run: >-
          batchrender --out out --size 640x480 --size 800x800 --size 1280x720
          --size 1080x1920 --size 1920x1080 scenes/*.json

  gather:
    name: check across sizes
    needs: render
    if: ${{ !cancelled() }}  # also after a failed render job: its frames are reported
    runs-on: ubuntu-latest
    timeout-minutes: 10
    steps:
      - uses: actions/checkout@v4
      - uses: actions/setup-python@v5
        with:
          python-version: "3.11"
      - name: Install batchrender
        run: python -m pip install .
      - name: Download every size's frames into one out/
        uses: actions/download-artifact@v4
        with:
          pattern: frames-*
          path: out
          merge-multiple: true
      - name: Cross-size check
        shell: bash
        run: |
          status=0
          batchrender check out --junit out/junit.xml > check.txt || status=$?
          cat check.txt
          { echo '```'; cat check.txt; echo '```'; } >> "$GITHUB_STEP_SUMMARY"
          exit $status
      - name: Upload the report, JUnit XML and contact sheet
        if: ${{ !cancelled() }}
        uses: actions/upload-artifact@v4
        with:
          name: resolution-report
          path: |
            out/report.json
            out/junit.xml
            out/index.html
            out/*/*.png
          retention-days: 14
