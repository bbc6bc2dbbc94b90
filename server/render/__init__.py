"""The render side: what runs where a GL context is (a render process, a queue worker).

* ``process``: a render process's loop, spawned by the pool (server/worker/launch.py);
* ``dispatch``: one handler per job type of server/protocol.py, for both;
* ``queue_worker``: the Redis/RQ worker's tasks (``python -m server worker``);
* ``grading``, ``tradeoff``: the render-side halves of grading and of the trade-off;
* ``tradeoff_cli``: ``python -m server tradeoff``, a sweep on this process's own renderer.

The web process never imports this package (tests/unit/test_boundary.py).
"""
