# The user guide's long pages and the API reference (from the docstrings).
# Build: make docs (or .venv/bin/mkdocs build --strict --site-dir build/site); the site lands in build/site.
site_name: artrack
site_description: Articulated human-motion tracking with the Gaussian-like spatial priors of Hauberg, Sommer & Pedersen (ECCV 2010)
docs_dir: docs
site_dir: build/site
use_directory_urls: false
theme:
  name: readthedocs
  navigation_depth: 3

# every warning (a broken link, a docstring griffe cannot parse) fails `mkdocs build --strict`
validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn

markdown_extensions:
  - toc:
      permalink: true
  - tables
  - fenced_code

plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [src]
          options:
            docstring_style: numpy
            # some docstrings continue a numpy section (Parameters, Returns) with prose, which griffe reports
            # as untyped parameters or unparsable lines; those reports are off so that --strict still fails on
            # what breaks the site (a missing page or module, a broken link) but not on a docstring's wording
            docstring_options:
              warn_unknown_params: false
              warn_missing_types: false
              warnings: false
            show_submodules: true
            show_if_no_docstring: false
            show_source: false
            show_root_heading: false
            show_root_full_path: true
            members_order: source
            heading_level: 2
            filters: ["!^_"]

nav:
  - Home: index.md
  - User guide:
      - Tracking from point clouds alone: strangers.md
      - Several people in the clouds: people.md
      - BVH files from any exporter: bvh-exporters.md
      - Bad input and safety: safety.md
      - Layout of the package: layout.md
  - Measurements:
      - The paper's comparison: paper-reproduction.md
      - The fair protocol: fair-protocol.md
      - Do the spatial priors help?: study-priors.md
      - The study by regime (earlier): study-regimes.md
      - The motion library: priors-library.md
      - artrack track's filter: tracker-defaults.md
      - The walks: walks.md
      - Tried and not kept: tried-and-not-kept.md
      - Benchmarks: benchmarks.md
  - API reference:
      - Overview: api/index.md
      - artrack: api/artrack.md
      - artrack.cli: api/cli.md
      - artrack.viz: api/viz.md
      - artrack.bench: api/bench.md
      - artrack.experiments: api/experiments.md
      - artrack.tracking: api/tracking.md
      - artrack.filter: api/filter.md
      - artrack.initialisation: api/initialisation.md
      - artrack.search: api/search.md
      - artrack.priors: api/priors.md
      - artrack.observation: api/observation.md
      - artrack.simulation: api/simulation.md
      - artrack.manifold: api/manifold.md
      - artrack.io: api/io.md
      - artrack.core: api/core.md
