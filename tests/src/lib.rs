//! Workspace-level integration tests for dss; the tests live in `tests/tests/`.
