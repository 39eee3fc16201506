"""The API contract, generated from proto/openapi.yaml: for every path and operation of the
document, requests are made from what the document says (its examples, every value of every
enumerated parameter or body field, a conditional request, HEAD, an unknown parameter, every
method the path does not take, OPTIONS) against the real pdeface-server, and each reply's
status, headers, content type and body are checked against the response the document gives
for that status (schemas with jsonschema, Draft 2020-12 as OpenAPI 3.1 has it). Nothing about
the routes is written here: a route, parameter, header or schema added to the document is
tested by the next run, and a reply the document does not describe fails.
usage: PDEFACE_SERVER=build/server/pdeface-server python3 tests/contract/contract_test.py"""
import copy
import gzip
import json
import re
import sys
import urllib.parse

import jsonschema
import yaml

import harness

DOC = harness.openapi()
METHODS = ["get", "post", "put", "delete", "patch"]
checks = harness.Checks("contract")


def resolve(node):
    """Follows a local $ref ('#/components/...')."""
    while isinstance(node, dict) and "$ref" in node:
        ref = node["$ref"]
        assert ref.startswith("#/"), ref
        target = DOC
        for part in ref[2:].split("/"):
            target = target[part.replace("~1", "/").replace("~0", "~")]
        node = target
    return node


def schema_errors(schema, value):
    resolver = jsonschema.RefResolver(base_uri="", referrer=DOC)
    validator = jsonschema.Draft202012Validator(schema, resolver=resolver)
    return ["%s at %s" % (e.message[:200], "/".join(str(p) for p in e.absolute_path))
            for e in validator.iter_errors(value)]


def response_for(op, status):
    responses = op["responses"]
    for key in (str(status), "%dXX" % (status // 100)):
        if key in responses:
            return key, resolve(responses[key])
    return None, None


def allowed(path_item):
    methods = [m.upper() for m in METHODS if m in path_item]
    if "GET" in methods:
        methods.insert(methods.index("GET") + 1, "HEAD")
    return methods + ["OPTIONS"]


def check_reply(what, method, op, reply):
    key, resp = response_for(op, reply.status)
    if not checks.check(resp is not None, "%s: status %d is not in the document (%s)" %
                        (what, reply.status, ", ".join(op["responses"]))):
        return
    label = "%s -> %d" % (what, reply.status)
    for name, header in (resp.get("headers") or {}).items():
        header = resolve(header)
        value = reply.header(name)
        if header.get("required"):
            checks.check(value is not None, "%s: header %s is required and missing" % (label, name))
        if value is None:
            continue
        schema = header.get("schema", {})
        if "enum" in schema:
            checks.check(value in schema["enum"], "%s: %s: %r not in %s" % (label, name, value, schema["enum"]))
        if "pattern" in schema:
            checks.check(re.search(schema["pattern"], value) is not None,
                         "%s: %s: %r does not match %s" % (label, name, value, schema["pattern"]))
    body = reply.body
    if method == "HEAD" or reply.status == 304:
        checks.check(body == b"", "%s: a %s reply has a body" % (label, "HEAD" if method == "HEAD" else "304"))
        return
    length = reply.header("Content-Length")
    if length is not None:
        checks.check(int(length) == len(body), "%s: Content-Length %s, body %d bytes" % (label, length, len(body)))
    content = resp.get("content")
    if not content:
        checks.check(reply.status == 206 or body == b"", "%s: the document gives no content, the reply has %d bytes" %
                     (label, len(body)))
        return
    media = reply.media_type()
    if not checks.check(media in content, "%s: Content-Type %r is not one of %s" %
                        (label, reply.header("Content-Type"), list(content))):
        return
    if reply.header("Content-Encoding") == "gzip":
        body = gzip.decompress(body)
    elif reply.header("Content-Encoding"):
        return  # br / deflate from httplib: the decoded form is checked on the identity replies
    schema = content[media].get("schema", {})
    if media == "application/json":
        try:
            value = json.loads(body)
        except ValueError as e:
            checks.check(False, "%s: not JSON: %s" % (label, e))
            return
        for e in schema_errors(schema, value):
            checks.check(False, "%s: schema: %s" % (label, e))
    elif media == "model/gltf-binary":
        try:
            g = harness.glb_json(body)
            checks.check(g["asset"]["version"] == "2.0", "%s: asset.version %r" % (label, g["asset"].get("version")))
        except (ValueError, KeyError) as e:
            checks.check(False, "%s: not a glTF 2.0 binary: %s" % (label, e))
    elif media == "model/gltf+json":
        try:
            checks.check(json.loads(body)["asset"]["version"] == "2.0", "%s: asset.version" % label)
        except (ValueError, KeyError) as e:
            checks.check(False, "%s: not glTF JSON: %s" % (label, e))
    elif media == "application/yaml":
        try:
            yaml.safe_load(body)
        except yaml.YAMLError as e:
            checks.check(False, "%s: not YAML: %s" % (label, e))
    elif media == "text/html":
        checks.check(b"<html" in body[:512].lower(), "%s: not an HTML page" % label)
    elif media.startswith("text/"):
        try:
            body.decode("utf-8")
        except UnicodeDecodeError:
            checks.check(False, "%s: not UTF-8 text" % label)


def example_target(path, op, query):
    target = path
    for p in op.get("parameters", []):
        p = resolve(p)
        if p["in"] == "path":
            target = target.replace("{%s}" % p["name"], urllib.parse.quote(str(p["example"]), safe=""))
    if query:
        target += "?" + urllib.parse.urlencode(query)
    return target


def query_params(op):
    return [resolve(p) for p in op.get("parameters", []) if resolve(p)["in"] == "query"]


def request_cases(path, method, op):
    """(description, method, target, body, headers) made from the document."""
    cases = []
    params = query_params(op)
    examples = {p["name"]: p["example"] for p in params if "example" in p}
    body_example = None
    if "requestBody" in op:
        media = resolve(op["requestBody"])["content"]["application/json"]
        body_example = media.get("example")
        if not checks.check(body_example is not None, "%s %s: the request body has no example" % (method, path)):
            return cases
    base = example_target(path, op, {})
    cases.append(("defaults", method, base, body_example, {}))
    if examples:
        cases.append(("examples", method, example_target(path, op, examples), body_example, {}))
    # Every value of every enumerated query parameter, on top of the examples.
    for p in params:
        for value in resolve(p.get("schema", {})).get("enum", []):
            q = dict(examples)
            q[p["name"]] = value
            cases.append(("%s=%s" % (p["name"], value), method, example_target(path, op, q), body_example, {}))
    # Every value of every enumerated top-level body field, on top of the example body.
    if body_example is not None:
        schema = resolve(resolve(op["requestBody"])["content"]["application/json"]["schema"])
        for name, prop in schema.get("properties", {}).items():
            for value in resolve(prop).get("enum", []):
                b = copy.deepcopy(body_example)
                b[name] = value
                if name == "preset":
                    b.pop("keyframes", None)
                cases.append(("body %s=%s" % (name, value), method, base, b, {}))
    # Compressed on the wire where the client accepts it.
    target = example_target(path, op, examples)
    cases.append(("Accept-Encoding gzip", method, target, body_example, {"Accept-Encoding": "gzip"}))
    cases.append(("Accept-Encoding br", method, target, body_example, {"Accept-Encoding": "br"}))
    # Refused input: an unknown parameter, an unknown body key.
    if params:
        cases.append(("unknown parameter", method, example_target(path, op, {"bogus": "1"}), body_example, {}))
    if body_example is not None:
        cases.append(("unknown body key", method, base, {"bogus": 1}, {}))
        cases.append(("malformed body", method, base, b"{\"keyframes\": ", {"Content-Type": "application/json"}))
    return cases


def main():
    server = harness.Server()
    try:
        paths = DOC["paths"]
        for path, item in paths.items():
            for method in METHODS:
                if method not in item:
                    continue
                op = item[method]
                for desc, m, target, body, headers in request_cases(path, method, op):
                    what = "%s %s (%s)" % (m.upper(), target, desc)
                    reply = server.request(m.upper(), target, body=body, headers=headers)
                    check_reply(what, m.upper(), op, reply)
                    etag = reply.header("ETag")
                    if desc == "defaults" and m == "get":
                        head = server.request("HEAD", target, headers=headers)
                        check_reply("HEAD " + target, "HEAD", op, head)
                        checks.check(head.status == reply.status, "HEAD %s: %d, GET %d" % (target, head.status, reply.status))
                    # A conditional request where the document promises one.
                    if desc in ("defaults", "examples") and etag and reply.status == 200 and \
                            ("304" in op["responses"] or "412" in op["responses"]):
                        again = server.request(m.upper(), target, body=body, headers={"If-None-Match": etag})
                        check_reply("%s If-None-Match" % what, m.upper(), op, again)
                        checks.check(again.status == (304 if m == "get" else 412),
                                     "%s If-None-Match: %d" % (what, again.status))
                    if desc == "defaults":
                        checks.check(reply.status < 300, "%s: the document's defaults give %d: %s" %
                                     (what, reply.status, reply.body[:300]))
                    if desc == "examples":
                        checks.check(reply.status < 300, "%s: the document's examples give %d: %s" %
                                     (what, reply.status, reply.body[:300]))
            # Methods: what the path does not take is a 405 whose Allow is the document's list;
            # OPTIONS answers with the same list.
            allow = allowed(item)
            concrete = re.sub(r"\{[^}]+\}", "ict-hifi", path)
            for method in ["GET", "POST", "PUT", "DELETE", "PATCH"]:
                if method.lower() in item:
                    continue
                body = b"{}" if method in ("POST", "PUT", "PATCH") else None
                r = server.request(method, concrete, body=body,
                                   headers={"Content-Type": "application/json"} if body else {})
                checks.check(r.status == 405, "%s %s: %d, expected 405" % (method, concrete, r.status))
                checks.check(r.header("Allow") == ", ".join(allow), "%s %s: Allow %r, the document's %r" %
                             (method, concrete, r.header("Allow"), ", ".join(allow)))
                if r.media_type() == "application/json":
                    for e in schema_errors(DOC["components"]["schemas"]["Error"], r.json()):
                        checks.check(False, "%s %s: Error schema: %s" % (method, concrete, e))
            r = server.request("OPTIONS", concrete)
            checks.check(r.status == 204, "OPTIONS %s: %d" % (concrete, r.status))
            checks.check(r.header("Allow") == ", ".join(allow), "OPTIONS %s: Allow %r, the document's %r" %
                         (concrete, r.header("Allow"), ", ".join(allow)))
        # A path the document does not have is a 404 in the Error shape.
        r = server.request("GET", "/v1/no-such-route")
        checks.check(r.status == 404 and not schema_errors(DOC["components"]["schemas"]["Error"], r.json()),
                     "GET /v1/no-such-route: %d %s" % (r.status, r.body[:200]))
    finally:
        server.stop()
    checks.finish()


if __name__ == "__main__":
    main()
