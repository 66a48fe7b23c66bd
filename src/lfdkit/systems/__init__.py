"""The papers end to end, each a thin composition of ``motion``, ``robots``, ``latent`` (and later
``vision``, ``balance``, ``interact``). These layers never import ``systems``."""
