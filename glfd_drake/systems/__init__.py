"""Drake LeafSystems, one per file, wrapping the numerical cores for diagrams."""
