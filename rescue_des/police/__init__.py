"""The police decision: path features, V = Σ αᵢ c_ik, coefficient sets and learning rules."""
