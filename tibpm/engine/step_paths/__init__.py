"""The step paths: kernels that advance n steps (serial, thread pool, spin threads, domains)
and the choice among them."""
