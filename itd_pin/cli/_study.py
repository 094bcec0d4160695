"""The long studies' options and executor (reproduce, fidelity, estimation-study)."""

from __future__ import annotations

import argparse

from itd_pin.cli._common import one_line, output_option
from itd_pin.exceptions import InvalidInputError

DASK_TIMEOUT_S = 5.0


def dask_client(address: str):
    """A ``dask.distributed.Client`` on ``address``, or a one-line error within
    :data:`DASK_TIMEOUT_S` when no scheduler answers there."""
    import logging

    try:
        from dask.distributed import Client
    except ImportError:
        raise InvalidInputError(
            "--dask-scheduler", "needs Dask: pip install 'itd-pin[dask]'"
        ) from None
    quiet = [logging.getLogger(n) for n in ("distributed", "distributed.client", "tornado")]
    levels = [lg.level for lg in quiet]
    for lg in quiet:  # its own retries log tracebacks; the one line below says it all
        lg.setLevel(logging.CRITICAL)
    try:
        _identify(address, DASK_TIMEOUT_S)  # Client's own timeout misses a silent peer
        return Client(address, timeout=DASK_TIMEOUT_S)
    except Exception as exc:  # whatever the peer sent (bytes that are no reply): one line
        raise InvalidInputError(
            "--dask-scheduler",
            f"no Dask scheduler answered at {address} within {DASK_TIMEOUT_S:g} s "
            f"({one_line(exc) or type(exc).__name__}); start one (`dask scheduler`) and give "
            "its address, or drop --dask-scheduler to use the local process pool",
        ) from None
    finally:
        for lg, level in zip(quiet, levels, strict=True):
            lg.setLevel(level)


def _identify(address: str, timeout: float) -> dict:
    """Ask the scheduler at ``address`` who it is, all within ``timeout`` [s] (connection,
    handshake and answer): ``Client(address, timeout=...)`` waits for ever on an endpoint
    that accepts the connection and never answers (40 s, 611 s until interrupted).

    Raises:
        TimeoutError: No answer within ``timeout``.
        Exception: Whatever the peer's bytes made of the reply (an endpoint that is not a
            Dask scheduler).
    """
    import asyncio

    from distributed.comm import connect

    async def identity() -> dict:
        comm = await connect(address, timeout=timeout)
        try:
            await comm.write({"op": "identity"})
            reply = await comm.read()
        finally:
            comm.abort()
        if not isinstance(reply, dict) or reply.get("type") != "Scheduler":
            raise ValueError(f"the endpoint is not a Dask scheduler (it answered {reply!r:.60})")
        return reply

    return asyncio.run(asyncio.wait_for(identity(), timeout))


def study_options(p: argparse.ArgumentParser, out: str, quick: str, report: str) -> None:
    """The options shared by the long studies (reproduce, fidelity, estimation-study)."""
    output_option(p, "--out", "dir", "output folder (figures, results)", default=out)
    p.add_argument("--quick", action="store_true", help=quick)
    output_option(p, "--json", "json", "also write the results JSON to PATH", allow_stdout=True)
    output_option(p, "--report", "text", f"also write the generated {report}")
    p.add_argument("--dask-scheduler", metavar="ADDRESS", help="run the runs on a Dask cluster")
    p.add_argument("--serial", action="store_true", help="no process pool (debugging)")


def run_study(run, args: argparse.Namespace) -> dict:
    """Run a long study (``reproduce`` or ``fidelity``) on the chosen executor."""
    if getattr(args, "dask_scheduler", None):
        executor = dask_client(args.dask_scheduler)
    else:
        executor = "serial" if getattr(args, "serial", False) else "process"
    try:
        return run(
            args.out,
            quick=args.quick,
            executor=executor,
            json_path=args.json,
            report_path=args.report,
        )
    finally:
        if not isinstance(executor, str):
            executor.close()
