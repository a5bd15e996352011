"""The stages of the learning DAG (DESIGN.md), one module each, and the runner that orders them."""
