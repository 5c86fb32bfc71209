//! slung-vecenv (in progress).
