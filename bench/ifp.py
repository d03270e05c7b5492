"""IFP/1.0 latency and throughput benchmark; see aria/ifp/bench.py.

    .venv/bin/python bench/ifp.py [--requests N] [--fps F]
"""

import sys

from aria.ifp.bench import main

if __name__ == "__main__":
    sys.exit(main())
