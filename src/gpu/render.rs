//! Scene renderer (in progress).
