"""AdaBound (Luo et al. 2019) as an optax transformation: Adam whose per-parameter step is
clipped to bounds that converge to `final_lr` (the update rule of the `adabound` package; see
shared/design/training-stack.md section 5)."""

import jax
import jax.numpy as jnp
import optax


def adabound(lr=1e-3, final_lr=0.1, b1=0.9, b2=0.999, gamma=1e-3, eps=1e-8):
    def init(p):
        z = jax.tree_util.tree_map(jnp.zeros_like, p)
        return dict(t=jnp.zeros([], jnp.int32), m=z, v=z)

    def update(g, st, params=None):
        t = st["t"] + 1
        tf = t.astype(jnp.float32)
        m = jax.tree_util.tree_map(lambda m, g: b1 * m + (1 - b1) * g, st["m"], g)
        v = jax.tree_util.tree_map(lambda v, g: b2 * v + (1 - b2) * g * g, st["v"], g)
        step = lr * jnp.sqrt(1 - b2**tf) / (1 - b1**tf)
        lo = final_lr * (1 - 1 / (gamma * tf + 1))
        hi = final_lr * (1 + 1 / (gamma * tf))
        upd = jax.tree_util.tree_map(
            lambda m, v: -jnp.clip(step / (jnp.sqrt(v) + eps), lo, hi) * m, m, v
        )
        return upd, dict(t=t, m=m, v=v)

    return optax.GradientTransformation(init, update)
