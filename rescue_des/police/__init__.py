"""The police decision: path features, V = Σ αᵢ c_ik, coefficient sets and learning rules, the
``Learner`` protocol (``learner``) and the one registry of police methods (``registry``)."""
