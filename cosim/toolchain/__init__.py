"""Builds our FMUs: pythonfmu's builder, our bundling of the model code under names of its own,
our Linux libraries (shim/), the per-user cache of built FMUs, and what native hosts need."""
