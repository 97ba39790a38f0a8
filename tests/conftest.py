"""Session set-up shared by every test module."""

import signal

# A shell starts a background job (`make test &`) with SIGINT ignored, and the children inherit it;
# the Ctrl-C tests send SIGINT to the `hil` processes they start, which must take it as a user's Ctrl-C.
if signal.getsignal(signal.SIGINT) is signal.SIG_IGN:
    signal.signal(signal.SIGINT, signal.default_int_handler)
