//! delta-app: placeholder, being written.
