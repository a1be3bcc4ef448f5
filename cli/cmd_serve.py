"""``raabb serve``: the gRPC service (raabb.v1.Verifier, health, reflection)."""

from __future__ import annotations

import logging

import click

from cli.common import handle_errors
from cli.service import DEFAULT_MAX_CONCURRENT, DEFAULT_MAX_MESSAGE_MB, format_address, serve


@click.command("serve")
@click.option("--host", default="127.0.0.1", show_default=True,
              help="Address to listen on. The service has no TLS and no authentication: keep "
                   "it on loopback unless the network is trusted.")
@click.option("--port", type=click.IntRange(0, 65535), default=50051, show_default=True,
              help="Port (0: any free port, printed at start).")
@click.option("--max-concurrent", type=click.IntRange(1, 4096), default=DEFAULT_MAX_CONCURRENT,
              show_default=True,
              help="Calls (Prove, Sweep, Check, ListAlgorithms) in flight at once; more get "
                   "RESOURCE_EXHAUSTED. Health checks are not counted.")
@click.option("--max-message-mb", type=click.IntRange(1, 2047), default=DEFAULT_MAX_MESSAGE_MB,
              show_default=True, help="Largest message sent or received, MiB.")
@click.option("--max-jobs", type=click.IntRange(1, 64), default=None,
              help="Largest worker-process count a call may ask for [default: CPUs, at least 2].")
@click.option("--allow-plugins", is_flag=True,
              help="Accept plug-in algorithms sent as Python source. THIS RUNS THE CLIENT'S CODE "
                   "ON THE SERVER, with the server's rights: only for trusted clients. Without "
                   "it, plug-in source is refused (PERMISSION_DENIED).")
@click.option("--grace", type=click.FloatRange(0, 3600), default=30.0, show_default=True,
              help="On SIGTERM/SIGINT, seconds the calls in flight get to finish (a second "
                   "signal stops at once).")
@click.option("--drain-delay", type=click.FloatRange(0, 600), default=1.0, show_default=True,
              help="On SIGTERM/SIGINT, seconds health reports NOT_SERVING before new calls are "
                   "refused.")
@click.option("-v", "--verbose", is_flag=True, help="Log every call.")
@handle_errors
def serve_cmd(host: str, port: int, max_concurrent: int, max_message_mb: int,
              max_jobs: int | None, allow_plugins: bool, grace: float, drain_delay: float,
              verbose: bool) -> None:
    """Serve raabb over gRPC (raabb.v1.Verifier: Prove, Sweep, Check, ListAlgorithms).

    Standard health checking (grpc.health.v1) and server reflection are on, so grpcurl
    works without the .proto. On SIGTERM health goes NOT_SERVING, new calls are refused
    after --drain-delay, and calls in flight get --grace seconds to finish. Plug-in source
    is code execution and is refused unless --allow-plugins is given.
    """
    logging.basicConfig(level=logging.DEBUG if verbose else logging.INFO,
                        format="%(asctime)s %(levelname)s %(name)s: %(message)s")
    if allow_plugins:
        logging.getLogger("raabb.service").warning(
            "--allow-plugins: clients can run Python code on this machine")

    def ready(bound: int) -> None:
        click.echo(f"raabb serve: listening on {format_address(host, bound)}", err=True)

    serve(host, port, grace=grace, drain_delay=drain_delay, on_ready=ready,
          max_concurrent=max_concurrent, max_message_mb=max_message_mb,
          allow_plugins=allow_plugins, max_jobs=max_jobs)


def register(main: click.Group) -> None:
    main.add_command(serve_cmd)
