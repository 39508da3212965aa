# Configuration of openapi-python-client for the wetclutch API (tests/contract/run.sh uses it,
# and so can anyone generating a client: `openapi-python-client generate --url
# http://127.0.0.1:8080/openapi.json --config openapi-python-client.yml --meta none`).
project_name_override: wetclutch-client
package_name_override: wetclutch_client
# The generator reads only JSON, octet-stream and text/* bodies; an SVG plot is text, so its
# routes return `str` instead of being dropped with a warning.
content_type_overrides:
  image/svg+xml: text/plain
