//! Ipopt back-end (under construction).
