"""``hpts lsp`` driven through the protocol: a ``hpts lsp`` subprocess spoken to
in JSON-RPC over its stdin/stdout pipes, as an editor does (diagnostics, completion,
hover, definition, references, symbols, formatting)."""

from __future__ import annotations

import json
import os
import queue
import subprocess
import sys
import threading
from pathlib import Path

import pytest

from hpts.fmt import format_source

ROOT = Path(__file__).resolve().parents[1]
HOST = {
    "host": "test-host (a signature file standing in for the director's)",
    "primitives": [
        {"name": "look_at", "doc": "Frame the actor's face in the camera.",
         "params": [{"name": "camera", "kind": "camera", "doc": "the camera"},
                    {"name": "actor", "kind": "actor", "doc": "who to look at"},
                    {"name": "gain", "kind": "number", "default": 1.0, "doc": "servo gain"}],
         "handle": ["status", "error"]},
        {"name": "follow", "doc": "Walk along a route.",
         "params": [{"name": "body", "kind": "actor"}, {"name": "route", "kind": "list"}],
         "handle": ["status"]},
    ],
    "events": [{"name": "zone_enter", "doc": "an actor enters a zone"}],
}
COMMON = """\
machine Helper(seconds: number = 1.0)
    initial state Wait for ..5s
        -> Done on timeout
    final state Done
"""
MAIN = """\
import "common.hpts"

machine Shoot(cam, actor)
    resources viewpoint
    var shot = none
    var helper = none

    initial state Frame uses viewpoint
        on enter: shot = look_at(cam, actor); helper = start Helper(seconds=2)
        -> Hold when shot.done
        -> Frame on zone_enter
    state Hold
        region eyes
            initial state Blink
                -> Blink after 2s
        -> Frame on again
"""


class Client:
    """A minimal LSP client: Content-Length framed JSON-RPC over the pipes."""

    def __init__(self, args: list[str]) -> None:
        env = dict(os.environ, PYTHONPATH=str(ROOT))
        self.proc = subprocess.Popen([sys.executable, "-m", "hpts", "lsp", *args], cwd=ROOT,
                                     env=env, stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                     stderr=subprocess.PIPE)
        self.inbox: queue.Queue = queue.Queue()
        self.notes: list[dict] = []
        self.next_id = 0
        threading.Thread(target=self._read, daemon=True).start()

    def _read(self) -> None:
        out = self.proc.stdout
        while True:
            headers = {}
            while True:
                line = out.readline()
                if not line:
                    self.inbox.put(None)
                    return
                line = line.decode().strip()
                if not line:
                    break
                k, v = line.split(":", 1)
                headers[k.lower()] = v.strip()
            body = out.read(int(headers["content-length"]))
            self.inbox.put(json.loads(body))

    def send(self, msg: dict) -> None:
        msg["jsonrpc"] = "2.0"
        data = json.dumps(msg).encode()
        self.proc.stdin.write(b"Content-Length: %d\r\n\r\n" % len(data) + data)
        self.proc.stdin.flush()

    def _next(self) -> dict:
        msg = self.inbox.get(timeout=60)
        assert msg is not None, self.proc.stderr.read().decode()
        return msg

    def request(self, method: str, params: dict) -> object:
        self.next_id += 1
        rid = self.next_id
        self.send({"id": rid, "method": method, "params": params})
        while True:
            msg = self._next()
            if msg.get("id") == rid and "method" not in msg:
                assert "error" not in msg, msg
                return msg.get("result")
            if "method" in msg:
                self.notes.append(msg)
                if "id" in msg:  # a request of the server (e.g. registerCapability)
                    self.send({"id": msg["id"], "result": None})

    def notify(self, method: str, params: dict) -> None:
        self.send({"method": method, "params": params})

    def diagnostics(self, uri: str, version: int) -> list[dict]:
        """The diagnostics published for ``uri`` at ``version`` (waits for them)."""
        while True:
            for n in self.notes:
                p = n.get("params", {})
                if n["method"] == "textDocument/publishDiagnostics" and p.get("uri") == uri \
                        and p.get("version") == version:
                    return p["diagnostics"]
            msg = self._next()
            if "method" in msg:
                self.notes.append(msg)

    def close(self) -> None:
        try:
            self.request("shutdown", {})
            self.notify("exit", {})
            self.proc.wait(timeout=10)
        finally:
            if self.proc.poll() is None:
                self.proc.kill()
            for f in (self.proc.stdin, self.proc.stdout, self.proc.stderr):
                f.close()


@pytest.fixture(scope="module")
def workspace(tmp_path_factory) -> Path:
    d = tmp_path_factory.mktemp("ws")
    (d / "common.hpts").write_text(COMMON)
    (d / "main.hpts").write_text(MAIN)
    (d / "host.json").write_text(json.dumps(HOST))
    return d


@pytest.fixture(scope="module")
def client(workspace: Path):
    c = Client(["--host", str(workspace / "host.json")])
    c.request("initialize", {"processId": None, "rootUri": workspace.as_uri(),
                             "capabilities": {}})
    c.notify("initialized", {})
    yield c
    c.close()


def uri(workspace: Path, name: str) -> str:
    return (workspace / name).as_uri()


def open_doc(client: Client, u: str, text: str, version: int = 1) -> list[dict]:
    client.notify("textDocument/didOpen", {"textDocument": {
        "uri": u, "languageId": "hpts", "version": version, "text": text}})
    return client.diagnostics(u, version)


def change(client: Client, u: str, text: str, version: int) -> list[dict]:
    client.notify("textDocument/didChange", {"textDocument": {"uri": u, "version": version},
                                             "contentChanges": [{"text": text}]})
    return client.diagnostics(u, version)


def pos(text: str, needle: str, offset: int = 0) -> dict:
    """The position of ``needle``'s first occurrence (+ offset characters)."""
    i = text.index(needle) + offset
    line = text.count("\n", 0, i)
    return {"line": line, "character": i - (text.rfind("\n", 0, i) + 1)}


def test_diagnostics_as_you_type(client: Client, workspace: Path) -> None:
    u = uri(workspace, "typing.hpts")
    text = "machine M\n    initial state A\n        -> Nowhere on go\n"
    diags = open_doc(client, u, text)
    assert len(diags) == 1
    d = diags[0]
    assert d["severity"] == 1 and "Nowhere" in d["message"]
    assert d["range"] == {"start": {"line": 2, "character": 11},
                          "end": {"line": 2, "character": 18}}  # the word Nowhere
    # fixed: no error; a state nothing enters is a warning
    diags = change(client, u, text.replace("Nowhere", "B") + "    state B\n    state C\n", 2)
    assert [(x["severity"], x["range"]["start"]["line"]) for x in diags] == [(2, 4)]
    # a primitive the host does not know, with the host's suggestion
    diags = change(client, u, "machine M\n    var s = none\n    initial state A\n"
                   "        on enter: s = look_att(1, 2)\n", 3)
    assert len(diags) == 1 and "look_att" in diags[0]["message"] and \
        "look_at" in diags[0]["message"].replace("look_att", "")
    # a call missing a parameter the host's signature requires
    diags = change(client, u, "machine M(cam)\n    var s = none\n    initial state A\n"
                   "        on enter: s = look_at(cam)\n", 5)
    assert [d["message"] for d in diags] == ["look_at() needs 'actor'"]
    # a syntax error while typing
    diags = change(client, u, "machine M\n    initial state A\n        -> \n", 6)
    assert diags and diags[0]["range"]["start"]["line"] == 2


def test_error_in_an_imported_file_shows_on_the_import(client: Client, workspace: Path) -> None:
    (workspace / "broken.hpts").write_text("machine B\n    initial state X\n        -> Y\n")
    u = uri(workspace, "imports_broken.hpts")
    diags = open_doc(client, u, 'import "broken.hpts"\nmachine A\n    initial state S\n')
    assert len(diags) == 1
    assert diags[0]["range"]["start"] == {"line": 0, "character": 8}
    assert "broken.hpts:3:12" in diags[0]["message"] and "Y" in diags[0]["message"]


def labels(result) -> dict[str, dict]:
    items = result["items"] if isinstance(result, dict) else result
    return {i["label"]: i for i in items}


def test_completion_by_context(client: Client, workspace: Path) -> None:
    u = uri(workspace, "main.hpts")
    assert open_doc(client, u, MAIN) == []
    # after '->': the states of the machine under the cursor
    got = labels(client.request("textDocument/completion", {
        "textDocument": {"uri": u}, "position": pos(MAIN, "-> Hold", 3)}))
    assert {"Frame", "Hold", "Blink", "resume"} <= set(got) and "Wait" not in got
    # after 'start ': machines, the imported one too
    got = labels(client.request("textDocument/completion", {
        "textDocument": {"uri": u}, "position": pos(MAIN, "start Helper", 6)}))
    assert set(got) == {"Shoot", "Helper"}
    assert got["Helper"]["detail"] == "machine Helper(seconds)"
    # after 'on ': events of the program and of the host
    got = labels(client.request("textDocument/completion", {
        "textDocument": {"uri": u}, "position": pos(MAIN, "on zone_enter", 3)}))
    assert {"zone_enter", "again", "enter", "exit", "timeout"} <= set(got)
    # anywhere else: keywords, variables, built-ins, host primitives with parameters
    got = labels(client.request("textDocument/completion", {
        "textDocument": {"uri": u}, "position": pos(MAIN, "look_at(cam")}))
    assert {"state", "when", "shot", "helper", "cam", "viewpoint", "len"} <= set(got)
    la = got["look_at"]
    assert la["insertText"] == "look_at(${1:camera}, ${2:actor})"  # gain has a default
    assert la["insertTextFormat"] == 2 and la["detail"] == \
        "look_at(camera: camera, actor: actor, gain: number = 1.0)"
    assert "Frame the actor's face" in la["documentation"]["value"]


def test_hover_primitive_state_machine(client: Client, workspace: Path) -> None:
    u = uri(workspace, "main.hpts")
    h = client.request("textDocument/hover", {"textDocument": {"uri": u},
                                              "position": pos(MAIN, "look_at(", 2)})
    value = h["contents"]["value"]
    assert "Frame the actor's face in the camera." in value and "`gain` *number*" in value
    h = client.request("textDocument/hover", {"textDocument": {"uri": u},
                                              "position": pos(MAIN, "state Frame", 7)})
    value = h["contents"]["value"]
    assert "uses **viewpoint**" in value
    assert "`-> Hold when shot.done`" in value and "`-> Frame on zone_enter`" in value
    h = client.request("textDocument/hover", {"textDocument": {"uri": u},
                                              "position": pos(MAIN, "start Helper", 7)})
    assert "machine Helper(seconds: number = 1.0)" in h["contents"]["value"]
    assert client.request("textDocument/hover", {"textDocument": {"uri": u},
                                                 "position": {"line": 1, "character": 0}}) \
        is None


def test_definition_and_references(client: Client, workspace: Path) -> None:
    u = uri(workspace, "main.hpts")
    common = uri(workspace, "common.hpts")
    # a transition's target -> the state
    d = client.request("textDocument/definition", {"textDocument": {"uri": u},
                                                   "position": pos(MAIN, "-> Hold", 4)})
    assert d == [{"uri": u, "range": {"start": pos(MAIN, "Hold\n    "),
                                      "end": pos(MAIN, "Hold\n    ", 4)}}]
    # a started machine -> its definition in the imported file
    d = client.request("textDocument/definition", {"textDocument": {"uri": u},
                                                   "position": pos(MAIN, "Helper(", 1)})
    assert d[0]["uri"] == common and d[0]["range"]["start"] == {"line": 0, "character": 8}
    # the import string -> the file
    d = client.request("textDocument/definition", {"textDocument": {"uri": u},
                                                   "position": pos(MAIN, "common.hpts", 2)})
    assert d[0]["uri"] == common
    # a variable read in a guard -> its var line
    d = client.request("textDocument/definition", {"textDocument": {"uri": u},
                                                   "position": pos(MAIN, "shot.done", 1)})
    assert d[0]["range"]["start"] == pos(MAIN, "shot = none")
    # references of the state Frame: its definition, two targets
    refs = client.request("textDocument/references", {
        "textDocument": {"uri": u}, "position": pos(MAIN, "state Frame", 6),
        "context": {"includeDeclaration": True}})
    lines = sorted(r["range"]["start"]["line"] for r in refs)
    assert lines == [7, 10, 15]
    refs = client.request("textDocument/references", {
        "textDocument": {"uri": u}, "position": pos(MAIN, "var shot", 5),
        "context": {"includeDeclaration": False}})
    assert sorted(r["range"]["start"]["line"] for r in refs) == [8, 9]


def test_document_symbols_outline(client: Client, workspace: Path) -> None:
    u = uri(workspace, "main.hpts")
    syms = client.request("textDocument/documentSymbol", {"textDocument": {"uri": u}})
    assert [s["name"] for s in syms] == ["Shoot"]
    kids = {c["name"]: c for c in syms[0]["children"]}
    assert list(kids) == ["shot", "helper", "Frame", "Hold"]
    assert syms[0]["range"]["start"]["line"] == 2 and syms[0]["range"]["end"]["line"] == 15
    eyes = kids["Hold"]["children"]
    assert [e["name"] for e in eyes] == ["eyes"] and \
        [b["name"] for b in eyes[0]["children"]] == ["Blink"]


def test_formatting_edit_is_the_formatter_output(client: Client, workspace: Path) -> None:
    u = uri(workspace, "ugly.hpts")
    ugly = "machine  M\n  var x=1   # one\n  initial state A\n     -> A when x>0 do x=x+1\n"
    open_doc(client, u, ugly)
    edits = client.request("textDocument/formatting", {
        "textDocument": {"uri": u}, "options": {"tabSize": 4, "insertSpaces": True}})
    assert len(edits) == 1
    assert edits[0]["newText"] == format_source(ugly)[0] == (
        "machine M\n    var x = 1  # one\n    initial state A\n"
        "        -> A when x > 0 do x = x + 1\n")
    change(client, u, "machine M\n  initial state A\n    -> \n", 2)
    assert client.request("textDocument/formatting", {
        "textDocument": {"uri": u}, "options": {"tabSize": 4, "insertSpaces": True}}) == []


def test_unknown_host_is_a_usage_error() -> None:
    out = subprocess.run([sys.executable, "-m", "hpts", "lsp", "--host", "no_such_host"],
                         cwd=ROOT, env=dict(os.environ, PYTHONPATH=str(ROOT)),
                         capture_output=True, text=True, timeout=60)
    assert out.returncode == 2 and "--host no_such_host: no such host" in out.stderr


def test_textmate_grammar_patterns_read_the_library() -> None:
    import re

    g = json.loads((ROOT / "tools" / "editors" / "hpts.tmLanguage.json").read_text())
    assert g["scopeName"] == "source.hpts" and g["fileTypes"] == ["hpts"]
    repo = g["repository"]
    pats = [p for p in repo.values() if "match" in p]
    pats += [p for p in repo["expression"]["patterns"] if "match" in p]
    for p in pats:
        re.compile(p["match"])  # Oniguruma syntax used is Python-compatible
    state = re.compile(repo["state"]["match"])
    m = state.match("    adaptation for vision, legs state Blink")
    assert m and m.group(3) == "Blink"
    text = (ROOT / "stories" / "behaviours" / "observe_paintings.hpts").read_text()
    machines = [re.match(repo["machine"]["match"], ln) for ln in text.splitlines()]
    assert [m.group(2) for m in machines if m] == ["ObservePaintings"]
    targets = re.findall(repo["transition"]["match"], text)
    assert ("->", "End") in targets


def test_rename_a_state_everywhere(client: Client, workspace: Path) -> None:
    u = uri(workspace, "main.hpts")
    edit = client.request("textDocument/rename", {
        "textDocument": {"uri": u}, "position": pos(MAIN, "-> Frame on", 4),
        "newName": "Compose"})
    edits = edit["changes"][u]
    assert sorted(e["range"]["start"]["line"] for e in edits) == [7, 10, 15]
    assert all(e["newText"] == "Compose" for e in edits)
    lines = MAIN.splitlines()
    for e in edits:  # each edit covers exactly the word Frame
        r = e["range"]
        assert lines[r["start"]["line"]][r["start"]["character"]:r["end"]["character"]] == "Frame"


def test_signature_help_while_typing_arguments(client: Client, workspace: Path) -> None:
    u = uri(workspace, "sig.hpts")
    text = ('import "common.hpts"\nmachine M\n    var s = none\n    var h = none\n'
            '    initial state A\n        on enter: s = look_at(cam, "a, (b"\n')
    open_doc(client, u, text)
    line = text.splitlines()[5]
    h = client.request("textDocument/signatureHelp", {
        "textDocument": {"uri": u}, "position": {"line": 5, "character": len(line)}})
    assert h["signatures"][0]["label"] == \
        "look_at(camera: camera, actor: actor, gain: number = 1.0)"
    assert h["activeParameter"] == 1  # the comma inside the string does not count
    assert h["signatures"][0]["documentation"] == "Frame the actor's face in the camera."
    text2 = text.replace('look_at(cam, "a, (b"', "h = start Helper(")
    change(client, u, text2, 2)
    line = text2.splitlines()[5]
    h = client.request("textDocument/signatureHelp", {
        "textDocument": {"uri": u}, "position": {"line": 5, "character": len(line)}})
    assert h["signatures"][0]["label"] == "start Helper(seconds: number)"
    assert client.request("textDocument/signatureHelp", {
        "textDocument": {"uri": u}, "position": {"line": 4, "character": 5}}) is None


STATECHART = """\
machine M
    events ping, call.ring
    var x = 0
    initial state P
        region L
            initial state L1
                -> L2 on call.* when in(R1)
            final state L2
        region R
            initial state R1
                -> internal on ping do x = x + 1
            final state R2
        -> Q on done(L)
        -> L2, R2 on ping
    state Q
        -> resume shallow P on call.ring
"""


def test_statechart_syntax_references_and_events(client: Client, workspace: Path) -> None:
    u = uri(workspace, "statechart.hpts")
    assert open_doc(client, u, STATECHART) == []
    # R2 as the second of two targets, R1 read by in(): both are references
    refs = client.request("textDocument/references", {
        "textDocument": {"uri": u}, "position": pos(STATECHART, "state R1", 6),
        "context": {"includeDeclaration": False}})
    assert [r["range"]["start"] for r in refs] == [pos(STATECHART, "R1)")]
    refs = client.request("textDocument/references", {
        "textDocument": {"uri": u}, "position": pos(STATECHART, "state R2", 6),
        "context": {"includeDeclaration": False}})
    assert [r["range"]["start"] for r in refs] == [pos(STATECHART, "R2 on ping")]
    # the composite of `resume shallow P` is a reference of P
    d = client.request("textDocument/definition", {
        "textDocument": {"uri": u}, "position": pos(STATECHART, "P on call.ring")})
    assert d[0]["range"]["start"] == pos(STATECHART, "P\n")
    # declared events are offered after `on`
    got = labels(client.request("textDocument/completion", {
        "textDocument": {"uri": u}, "position": pos(STATECHART, "on ping do", 3)}))
    assert {"ping", "call.ring", "done", "timeout"} <= set(got)
    h = client.request("textDocument/hover", {"textDocument": {"uri": u},
                                              "position": pos(STATECHART, "state P", 6)})
    value = h["contents"]["value"]
    assert "`-> Q on done(L)`" in value and "`-> L2, R2 on ping`" in value


def test_director_host_signatures(workspace: Path) -> None:
    """`--host director`: the director's own primitive table (contract 1)."""
    c = Client(["--host", "director"])
    try:
        c.request("initialize", {"processId": None, "rootUri": workspace.as_uri(),
                                 "capabilities": {}})
        c.notify("initialized", {})
        u = uri(workspace, "dir.hpts")
        text = ("machine M(cam, who)\n    var s = none\n    initial state A\n"
                "        on enter: s = look_att(cam, who)\n")
        diags = open_doc(c, u, text)
        assert len(diags) == 1 and "look_at" in diags[0]["message"].replace("look_att", "")
        got = labels(c.request("textDocument/completion", {
            "textDocument": {"uri": u}, "position": {"line": 3, "character": 20}}))
        assert got["look_at"]["detail"].startswith("look_at(camera: camera, target: place")
    finally:
        c.close()


def test_textmate_grammar_colours_dotted_events() -> None:
    import re

    g = json.loads((ROOT / "tools" / "editors" / "hpts.tmLanguage.json").read_text())
    ev = next(p for p in g["repository"]["expression"]["patterns"]
              if "emit" in p.get("match", ""))
    assert re.search(ev["match"], "-> A on call.* when x").group(2) == "call.*"
    assert re.search(ev["match"], "do emit call.ring({who: 1})").group(2) == "call.ring"
