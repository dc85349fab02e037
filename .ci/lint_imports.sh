#!/usr/bin/env bash
# lint-imports on the installed layout: cli/ and experiments/ install as mpadapt.cli and mpadapt.experiments
# (pyproject.toml [tool.setuptools.package-dir]), which a source checkout does not show to the import graph.
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
stage="$(mktemp -d)"
trap 'rm -rf "$stage"' EXIT
cp -r "$root/mpadapt" "$stage/mpadapt"
cp -r "$root/cli" "$stage/mpadapt/cli"
cp -r "$root/experiments" "$stage/mpadapt/experiments"
cd "$stage" && PYTHONPATH="$stage" lint-imports "$root/pyproject.toml"
