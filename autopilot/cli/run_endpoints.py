"""The UDP endpoints of each vehicle of `autopilot run`, from ``--out``, ``--listen`` and
``--sdk-out``: validated, no socket opened."""

from __future__ import annotations

import argparse

from autopilot.cli.options import OptionError
from autopilot.cli.run_options import (
    DEFAULT_FLEET_OUT,
    DEFAULT_LISTEN,
    DEFAULT_OUTS,
    DEFAULT_SDK_OUT,
)
from autopilot.link.endpoints import Endpoint, parse_endpoint


def endpoints_from_args(out: list[str] | None, listen: list[str] | None) -> list[Endpoint]:
    """One vehicle's endpoints: the ``--out`` URLs (default DEFAULT_OUTS), then the
    ``--listen`` ones (default DEFAULT_LISTEN unless ``--out`` is given; 'none': none)."""
    try:
        outs = [parse_endpoint(u) for u in (out or DEFAULT_OUTS)]
    except ValueError as exc:
        raise OptionError(f"--out: {exc}") from None
    urls = listen if listen is not None else ([] if out else [DEFAULT_LISTEN])
    if any(u.strip().lower() == "none" for u in urls):
        if len(urls) > 1:
            raise OptionError("--listen none cannot be combined with other --listen URLs")
        urls = []
    ins = []
    for url in urls:
        try:
            endpoint = parse_endpoint(url)
        except ValueError as exc:
            raise OptionError(f"--listen: {exc}") from None
        if endpoint.mode != "in":
            raise OptionError(f"--listen {url}: want udpin:HOST:PORT (or 'none'); "
                              "--out is for udpout endpoints")
        ins.append(endpoint)
    return outs + ins


def nth_endpoint(endpoint: Endpoint, i: int, option: str, count: int) -> Endpoint:
    """``endpoint`` with its port moved up by ``i`` (vehicle i of a fleet of ``count``);
    port 0 stays 0 (each vehicle its own ephemeral port)."""
    if endpoint.port == 0:
        return endpoint  # every vehicle its own ephemeral port
    if endpoint.port + count - 1 > 65535:
        raise OptionError(f"{option} {endpoint.url}: {count} vehicles need ports "
                          f"{endpoint.port}..{endpoint.port + count - 1}, beyond 65535")
    return Endpoint(endpoint.mode, endpoint.host, endpoint.port + i)


def fleet_endpoints(args: argparse.Namespace) -> list[list[Endpoint]]:
    """Each vehicle's endpoints in a fleet, validated, no socket opened: the shared
    ``--out`` endpoints first (the same in every vehicle, so a peer key means the same
    socket role in each), then vehicle i's SDK out (``--sdk-out`` port + i, left out where
    it is a shared endpoint or a listen port) and listen (``--listen`` port + i)."""

    def parse(url: str, option: str, mode: str) -> Endpoint:
        try:
            endpoint = parse_endpoint(url)
        except ValueError as exc:
            raise OptionError(f"{option}: {exc}") from None
        if endpoint.mode != mode:
            raise OptionError(f"{option} {url}: want udp{mode}:HOST:PORT")
        return endpoint

    count = args.count
    shared = [parse(u, "--out", "out") for u in (args.out or [DEFAULT_FLEET_OUT])]
    sdk_url = args.sdk_out or DEFAULT_SDK_OUT
    sdk = None if sdk_url.strip().lower() == "none" else parse(sdk_url, "--sdk-out", "out")
    if sdk is not None and sdk.port == 0:
        raise OptionError(f"--sdk-out {sdk_url}: needs a port")
    listen_urls = args.listen if args.listen is not None else [DEFAULT_LISTEN]
    if len(listen_urls) != 1:
        raise OptionError("--listen with --count > 1 takes one URL, the first vehicle's "
                          "(vehicle i listens on its port + i), or 'none'")
    listen = (None if listen_urls[0].strip().lower() == "none"
              else parse(listen_urls[0], "--listen", "in"))
    shared_addrs = {(e.host, e.port) for e in shared}
    listens = ([nth_endpoint(listen, i, "--listen", count) for i in range(count)]
               if listen is not None else [])
    listen_addrs = {(e.host, e.port) for e in listens if e.port}
    out: list[list[Endpoint]] = []
    for i in range(count):
        endpoints = list(shared)
        if sdk is not None:
            mine = nth_endpoint(sdk, i, "--sdk-out", count)
            if (mine.host, mine.port) not in shared_addrs | listen_addrs:
                endpoints.append(mine)
        if listens:
            endpoints.append(listens[i])
        out.append(endpoints)
    return out


def sdk_ports_left_out(args: argparse.Namespace, plans: list[list[Endpoint]]) -> list[str]:
    """A warning naming the vehicles whose SDK port is one of the fleet's listen ports
    (more than 20 vehicles on the default ports): ``fleet_endpoints`` leaves those out,
    since no SDK could bind them."""
    url = args.sdk_out or DEFAULT_SDK_OUT
    if url.strip().lower() == "none":
        return []
    sdk = parse_endpoint(url)
    listens = {(e.host, e.port) for plan in plans for e in plan if e.mode == "in"}
    missing = [i for i in range(len(plans)) if (sdk.host, sdk.port + i) in listens]
    if not missing:
        return []
    return [f"vehicles {missing[0]}..{missing[-1]} have no SDK endpoint: their SDK ports "
            f"{sdk.port + missing[0]}..{sdk.port + missing[-1]} are the fleet's own listen "
            "ports; move the ranges apart with --sdk-out or --listen"]
