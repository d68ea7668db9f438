"""What BlueOS's helper reads from an extension (docs/deploy.md "BlueOS extension").

BlueOS's helper service scans the TCP ports listening on 0.0.0.0 or ::, GETs `/` (a 200 with a <title>)
and `/register_service`, parses the JSON as its ServiceMetadata (name, description, icon, company,
version, webpage, api required; route, new_page, works_in_relative_paths ... optional) and puts the page in
its menu. With works_in_relative_paths true it proxies the page at /extensionv2/<name, lower-case
alphanumerics>/ (an nginx location with `proxy_set_header Host $host` (the port dropped), X-Real-IP,
X-Forwarded-For and X-Forwarded-Proto; no Upgrade, no X-Forwarded-Host or -Port), so the page uses relative
URLs only and the server's same-origin check allows for the dropped port (server.py). Source: bluerobotics/BlueOS core/services/helper/main.py (ServiceMetadata,
Helper.scan_ports, Helper.setup_nginx_route), read at commit 8e16119 (2026-08-21).
"""

from companion.domain.version import package_version

NAME = "North Finder"
ICON = "mdi-compass-rose"
"""A Material Design icon name, as BlueOS's menu draws them."""
WEBPAGE = ""
"""The project's public home page: none yet (BlueOS shows no link for an empty one)."""
REQUIRED = ("name", "description", "icon", "company", "version", "webpage", "api")


def register_service() -> dict:
    """GET /register_service: BlueOS's ServiceMetadata for the status page."""
    return {
        "name": NAME,
        "description": "True north from the gyro turntable: alignment state, heading and sigma, start and cancel",
        "icon": ICON,
        "company": "north-finder",
        "version": package_version(),
        "webpage": WEBPAGE,
        "api": "",
        "new_page": False,
        "works_in_relative_paths": True,
    }
