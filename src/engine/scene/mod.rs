//! Scenes: what a simulation contains, validated before anything is allocated.
