"""Trainer for the MRPNN network (algorithm.md section 5 and 7): JAX + optax on CPU (or a GPU when
JAX sees one), shards streamed from a gen-data directory, AdaBound, export to safetensors."""
