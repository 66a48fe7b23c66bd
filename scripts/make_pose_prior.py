"""Write the packaged prior of procedural performers, ``src/lfdkit/data/pose_prior_procedural.json``
(:func:`lfdkit.vision.pose_prior.fit_procedural_prior`; deterministic: rerun it after changing the
procedural generator). Usage: ``python scripts/make_pose_prior.py``."""

from lfdkit.vision.pose_prior import PROCEDURAL_PRIOR, fit_procedural_prior

if __name__ == "__main__":
    prior = fit_procedural_prior()
    prior.save(PROCEDURAL_PRIOR)
    print(f"wrote {PROCEDURAL_PRIOR} ({len(prior.components)} components)")
