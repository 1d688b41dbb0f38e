"""``make serve``: migrate the database to head, then run the API (+ workers + viewer)."""

from __future__ import annotations

import sys


def main() -> None:
    import uvicorn
    from pydantic import ValidationError

    from app.migrate import upgrade_to_head
    from app.settings import Settings

    try:
        settings = Settings()
    except ValidationError as err:
        sys.exit(f"beamsense: invalid settings:\n{err}")
    upgrade_to_head(settings.database_url)
    viewer = f"http://{settings.host}:{settings.viewer_port}" if settings.viewer_enabled else "off"
    print(
        f"beamsense API     {settings.api_url}/api\n"
        f"          docs    {settings.api_url}/docs\n"
        f"          page    {settings.api_url}/\n"
        f"          viewer  {viewer}\n"
        f"          db      {settings.database_url}\n"
        f"          workers {settings.workers} ({settings.executor})",
        flush=True,
    )
    uvicorn.run(
        "app.main:create_app",
        factory=True,
        host=settings.host,
        port=settings.port,
        log_level="info",
        timeout_graceful_shutdown=20,
    )


if __name__ == "__main__":
    main()
