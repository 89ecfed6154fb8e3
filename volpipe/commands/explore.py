"""``volpipe explore INPUT``: design a scene in the browser with volpipe's own renderer."""
from __future__ import annotations

import sys


def register(subparsers) -> None:
    """Add ``volpipe explore`` and its options to ``subparsers``.

    Parameters
    ----------
    subparsers : argparse._SubParsersAction
        Subcommand table of :func:`volpipe.cli.build_parser`; ``explore`` sets ``func``.
    """
    p = subparsers.add_parser(
        "explore", help="interactive explorer in the browser (transfer functions, trackball, save scene)",
        description="Serve a local web app showing volpipe's ray-cast image of INPUT (a volume "
                    "file, a volume-store entry, or a directory of timestep files) with a "
                    "trackball, 1-D/2-D transfer-function editors and Save scene. The app reads "
                    "and writes only inside the data directory (INPUT, or the folder holding it).")
    p.add_argument("input", metavar="INPUT", help="volume file, store entry or directory of timesteps")
    p.add_argument("--scene", metavar="SCENE.yaml", default=None, help="scene to start from")
    p.add_argument("--port", type=int, default=8765, help="TCP port (0: any free port; default 8765)")
    p.add_argument("--host", default="127.0.0.1",
                   help="interface to bind (default 127.0.0.1; others need --allow-remote)")
    p.add_argument("--allow-remote", action="store_true",
                   help="allow --host to be a non-loopback interface (anyone who can reach it "
                        "can read the data directory's volumes and write scenes into it)")
    p.add_argument("--open", action="store_true", help="open the page in the default web browser")
    p.set_defaults(func=run)


def run(args) -> int:
    """Run ``volpipe explore``: interactive explorer in the browser (transfer functions, trackball, save scene).

    Parameters
    ----------
    args : argparse.Namespace
        The ``volpipe explore`` options (:func:`register`).

    Returns
    -------
    int
        Exit status of ``volpipe explore``: 0 (errors are raised, and :func:`volpipe.cli.main` prints them).
    """
    from ..explore.app import Explorer, check_host, create_app, server_config
    from ..explore.security import new_token
    host = check_host(args.host, allow_remote=args.allow_remote)
    if not 0 <= args.port <= 65535:
        raise ValueError(f"--port {args.port}: expected 0..65535")
    import uvicorn
    explorer = Explorer(args.input, scene_path=args.scene)
    token = new_token()
    # Host names the server answers to: the loopback ones, and the --host given.
    config = server_config(create_app(explorer, token=token, hosts=[host]), host=host,
                           port=args.port)
    server = uvicorn.Server(config)
    shown = f"[{host}]" if ":" in host else host

    async def announce():  # print the URL once the socket is bound (port 0 → the real one)
        import asyncio
        while not server.started:
            await asyncio.sleep(0.05)
        port = server.servers[0].sockets[0].getsockname()[1]
        url = f"http://{shown}:{port}/?token={token}"
        print(f"volpipe explore: serving {explorer.data.root} at\n    {url}\n(open this URL; "
              "the token in it is needed by the page. Ctrl-C stops)", file=sys.stderr, flush=True)
        if args.open:
            import webbrowser
            webbrowser.open(url)

    import asyncio

    async def main():
        task = asyncio.create_task(announce())
        await server.serve()
        task.cancel()

    asyncio.run(main())
    return 0
