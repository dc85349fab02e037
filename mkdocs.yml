site_name: mpadapt
site_description: Context-driven adaptation of movement primitives (KL-regularised two-sub-policy REPS) and an experiment CLI
# No site_url: the built site opens from the file system (file://.../site/index.html) as well as from a server.
use_directory_urls: false
repo_name: mpadapt
docs_dir: docs
site_dir: site
strict: true
# the hooks and the bundled KaTeX's notes are sources, not pages
exclude_docs: |
  hooks/
  javascripts/katex/README.txt

theme:
  name: material
  font: false            # no Google Fonts: the site works offline (system fonts)
  features:
    - navigation.sections
    - navigation.top
    - navigation.footer
    - toc.follow
    - content.code.copy
    - search.highlight
  palette:
    - scheme: default
      primary: indigo
      accent: indigo

nav:
  - Getting started: index.md
  - The method: method.md
  - Running experiments: running.md
  - The result store: store.md
  - Reproducing the thesis: reproducing.md
  - "Rival methods: conditioning, Constrained ProMPs": methods.md
  - Extending: extending.md
  - Performance: performance.md
  - API reference: api.md
  - Development: development.md
  - Changelog: changelog.md

hooks:
  - docs/hooks/config_reference.py   # <!-- mpadapt:config-keys --> in running.md: the config keys from the code
  - docs/hooks/api_reference.py      # <!-- mpadapt:api --> in api.md: one entry per name in mpadapt.__all__

plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [.]
          options:
            docstring_style: numpy
            extensions:
              - docs/hooks/griffe_sphinx_roles.py:SphinxRolesAsCode   # :func:`x` -> `x`
            show_source: false
            show_root_heading: true
            show_root_full_path: false
            show_symbol_type_heading: true
            show_symbol_type_toc: true
            heading_level: 2
            members_order: source
            merge_init_into_class: true
            separate_signature: true
            show_signature_annotations: true
            signature_crossrefs: false
            filters: ["!^_"]

markdown_extensions:
  - admonition
  - attr_list
  - def_list
  - footnotes
  - tables
  - toc:
      permalink: true
  - pymdownx.arithmatex:
      generic: true      # rendered by the bundled KaTeX (docs/javascripts/katex), no CDN
  - pymdownx.details
  - pymdownx.highlight:
      anchor_linenums: true
  - pymdownx.inlinehilite
  - pymdownx.superfences
  - pymdownx.snippets:
      base_path: [.]     # --8<-- "examples/library.py" includes a file of the repository
      check_paths: true  # a missing file fails the build

extra_javascript:
  - javascripts/katex/katex.min.js
  - javascripts/katex/contrib/auto-render.min.js
  - javascripts/katex-init.js
extra_css:
  - javascripts/katex/katex.min.css
  - stylesheets/extra.css

validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn
  nav:
    not_found: warn
