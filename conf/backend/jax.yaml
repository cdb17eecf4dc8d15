# The JAX kernels (jitted, vmapped).
name: jax
