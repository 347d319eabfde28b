"""Keep TensorFlow's native start-up chatter off the user's terminal.

TensorFlow's C++ core prints INFO lines at import ("oneDNN custom operations are on ...",
"All log messages before absl::InitializeLog() ...") straight to file descriptor 2, past
Python and past ``TF_CPP_MIN_LOG_LEVEL``. :func:`filtered_native_stderr` sends descriptor 2 to a
temporary file while its block runs and then replays every line that is not such a known INFO
line, so real warnings and errors still reach the user.
"""

from __future__ import annotations

import os
import re
import sys
import tempfile
from contextlib import contextmanager

NOISE = re.compile(rb"oneDNN custom operations are on|All log messages before "
                   rb"absl::InitializeLog|Unable to register cu(DNN|FFT|BLAS) factory|"
                   rb"computation placer already registered|TF-TRT Warning|"
                   rb"cuda_(dnn|fft|blas)\.cc|This TensorFlow binary is optimized")


@contextmanager
def filtered_native_stderr():
    try:
        fd = sys.stderr.fileno()
    except (AttributeError, ValueError, OSError):  # no real stderr (some notebook kernels)
        yield
        return
    sys.stderr.flush()
    saved = os.dup(fd)
    with tempfile.TemporaryFile() as capture:
        os.dup2(capture.fileno(), fd)
        try:
            yield
        finally:
            sys.stderr.flush()
            os.dup2(saved, fd)
            os.close(saved)
            capture.seek(0)
            kept = [line for line in capture.read().splitlines(keepends=True)
                    if not NOISE.search(line)]
            if kept:
                text = b"".join(kept)
                buffer = getattr(sys.stderr, "buffer", None)
                if buffer is not None:
                    buffer.write(text)
                else:
                    sys.stderr.write(text.decode(errors="replace"))
                sys.stderr.flush()
