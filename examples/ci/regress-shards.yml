# A GitHub Actions workflow: one regression suite split over 4 machines, one merged report.
# Copy it to .github/workflows/ in your project and set CASES to your cases file; commit the
# baselines beside it (regress reads CASES' folder/baselines unless you pass --baselines).
# Each job runs the cases of its shard (a case's shard depends on its name only, so adding a
# case never moves another), uploads its --report folder, and the last job merges them. A failed
# run's merged report is the artifact to read and to approve: `phongpack report approve merged`
# in a checkout of the commit it ran writes its images as the new baselines (docs/regression.md,
# "A team's workflow").
name: regress (4 shards)

on: [push, pull_request]

env:
  CASES: examples/regression/cases.toml

jobs:
  regress:
    # Pinned: baselines are exact for one Mesa, and the renderer key ("llvmpipe") does not say
    # which; move to a newer image together with the approval of its run's report.
    runs-on: ubuntu-24.04
    strategy:
      fail-fast: false          # every shard runs, so the merged report holds every case
      matrix:
        shard: [1, 2, 3, 4]
    steps:
      - uses: actions/checkout@v4
      - uses: actions/setup-python@v5
        with:
          python-version: "3.11"
      - name: Mesa (EGL and llvmpipe, headless)
        run: sudo apt-get update -qq && sudo apt-get install -y -qq libegl1 libegl-mesa0 libgl1-mesa-dri
      - name: phongpack
        # Here the repository is phongpack itself. In your project install the phongpack you test
        # with: a path to its checkout (pip install ./tools/phongpack), or a wheel built from one
        # (pip wheel --no-deps ./phongpack -w tools/, then pip install tools/phongpack-*.whl).
        run: pip install .
      - name: regress, shard ${{ matrix.shard }}/4
        run: phongpack regress "$CASES" --shard ${{ matrix.shard }}/4 --report reports/shard-${{ matrix.shard }}
      - name: upload the shard's report (also when a case failed)
        if: always()
        uses: actions/upload-artifact@v4
        with:
          name: report-shard-${{ matrix.shard }}
          path: reports/shard-${{ matrix.shard }}
          if-no-files-found: error

  report:
    needs: regress
    if: always()                # merge the reports of failing shards too: that is when you read them
    runs-on: ubuntu-24.04
    steps:
      - uses: actions/checkout@v4
      - uses: actions/setup-python@v5
        with:
          python-version: "3.11"
      - run: pip install .      # as above; merging renders nothing: no Mesa needed
      - uses: actions/download-artifact@v4
        with:
          pattern: report-shard-*
          path: reports         # one folder per artifact: reports/report-shard-1, ...
      - name: merge
        # Exit status 1 when a case failed (the page is written all the same), 2 when a folder
        # is not a report; a shard whose report is missing is named in a warning line.
        run: phongpack report merge merged reports/report-shard-*
      - if: always()
        uses: actions/upload-artifact@v4
        with:
          name: regression-report
          path: merged
