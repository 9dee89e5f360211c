"""A behaviour's failing call reads ``file:line:col: primitive x() failed: MESSAGE``:
a host's user-facing error (``user_facing = True``, e.g. every
:class:`director.errors.DirectorError`) without its class name; any other exception
(a host bug) with it, so it is told apart."""

from __future__ import annotations

import textwrap

import pytest

from director.errors import BridgeError
from hpts.compiler import compile_source
from hpts.expr import HptsRuntimeError
from hpts.host import Host
from hpts.runtime import Runtime

SRC = textwrap.dedent("""
    machine M
        initial state S
            on enter: fail(1)
    """)


def _message(exc: Exception) -> str:
    host = Host()

    def fail(ctx, _x):
        raise exc

    host.register("fail", fail)
    rt = Runtime(compile_source(SRC, "t.hpts"), host)
    with pytest.raises(HptsRuntimeError) as e:
        rt.launch("M", {})
        rt.run(0.1)
    return str(e.value)


def test_a_user_facing_error_reads_as_its_message_at_the_call():
    msg = _message(BridgeError("unknown shot size 'huge'"))
    assert msg.startswith("t.hpts:4:19: "), msg
    assert msg.endswith("primitive fail() failed: unknown shot size 'huge'"), msg
    assert "BridgeError" not in msg


def test_a_host_bug_keeps_its_class_name():
    msg = _message(KeyError("x"))
    assert msg.startswith("t.hpts:4:") and msg.endswith("primitive fail() failed: KeyError: 'x'")
