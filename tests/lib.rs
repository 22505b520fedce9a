//! End-to-end tests for point live in tests/.
