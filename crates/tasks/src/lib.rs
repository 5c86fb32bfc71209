//! slung-tasks (in progress).
