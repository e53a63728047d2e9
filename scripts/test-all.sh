#!/usr/bin/env bash
# The README's test command: every check and test of the project, with its own set-up. The steps
# live in .ci/run, so that CI and users run exactly the same thing.
exec bash "$(dirname "$0")/../.ci/run" "$@"
