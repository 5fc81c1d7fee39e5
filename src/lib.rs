//! colloc library (under construction).
