"""The package's commands (console scripts); ``process_pool`` is what those that fan out use."""


def process_pool(workers):
    """
    Return a ``ProcessPoolExecutor`` of ``workers`` spawned (not forked) processes.

    A caller with threads (rclpy's and Fast DDS's, a test suite's) must not be forked: a
    forked child can wait for ever on a lock another thread held at the fork.
    """
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor
    return ProcessPoolExecutor(workers, mp_context=multiprocessing.get_context('spawn'))


def even_parts(items, most):
    """
    Return ``items`` (a list) in order as the fewest parts of at most ``most`` (>= 1) each.

    The parts' sizes differ by one at most: 10 items of at most 4 are 3, 3 and 4.
    """
    count = -(-len(items) // most)
    bounds = [i * len(items) // count for i in range(count + 1)]
    return [items[a:b] for a, b in zip(bounds, bounds[1:])]
