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
