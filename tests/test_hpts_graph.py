"""`hpts graph`'s back ends: DOT (checked by parsing it with pydot) and Mermaid
show every state, region, transition (with its pretty-printed guard), the
state marks, resources and the machine's priority expression."""

from __future__ import annotations

import re
from pathlib import Path

import pydot
import pytest

from hpts.compiler import compile_files, compile_source
from hpts.graph import GraphError, to_dot, to_mermaid

DATA = Path(__file__).parent / "data" / "hpts"
# pydot's parser (pinned through py_trees) uses pyparsing names deprecated upstream
pytestmark = pytest.mark.filterwarnings("ignore:.*deprecated.*:DeprecationWarning")


@pytest.fixture(scope="module")
def program():
    return compile_files([DATA / "observe_paintings.hpts", DATA / "two_regions.hpts"])


def dot_graph(text: str) -> pydot.Dot:
    graphs = pydot.graph_from_dot_data(text)
    assert graphs and len(graphs) == 1, "not one valid DOT graph"
    return graphs[0]


def all_nodes(g) -> dict[str, pydot.Node]:
    out = {n.get_name().strip('"'): n for n in g.get_nodes()}
    for sub in g.get_subgraphs():
        out.update(all_nodes(sub))
    return out


def all_edges(g) -> list[pydot.Edge]:
    out = list(g.get_edges())
    for sub in g.get_subgraphs():
        out += all_edges(sub)
    return out


def all_clusters(g) -> list[str]:
    out = []
    for sub in g.get_subgraphs():
        out.append(sub.get_name().strip('"'))
        out += all_clusters(sub)
    return out


def undot(text: str) -> str:
    """The value of a DOT quoted string (written independently of hpts.graph)."""
    if not (len(text) >= 2 and text[0] == text[-1] == '"'):
        return text
    out, i, inner = [], 0, text[1:-1]
    while i < len(inner):
        if inner[i] == "\\" and i + 1 < len(inner):
            nxt = inner[i + 1]
            out.append({"n": "\n", '"': '"', "\\": "\\"}.get(nxt, "\\" + nxt))
            i += 2
        else:
            out.append(inner[i])
            i += 1
    return "".join(out)


def label(x) -> str:
    return undot(x.get("label") or "")


def test_dot_of_observe_paintings(program) -> None:
    g = dot_graph(to_dot(program, "ObservePaintings"))
    nodes = all_nodes(g)
    states = {k.split("/")[-1]: v for k, v in nodes.items() if k.startswith("ObservePaintings/")}
    assert {"Init", "Observe", "Pause", "End", "H", "[*]"} <= set(states)
    assert "uses viewpoint for 2s..10s every 0.5s" in label(states["Observe"])
    assert "«adaptation»" in label(states["Pause"]) and "dashed" in states["Pause"].get("style")
    assert states["End"].get("peripheries") == "2"
    edges = [
        (
            e.get_source().strip('"').split("/")[-1],
            e.get_destination().strip('"').split("/")[-1],
            label(e),
        )
        for e in all_edges(g)
    ]
    assert ("[*]", "Init", "") in edges
    assert ("Observe", "End", "when shot.done or shot.impossible") in edges
    assert ("Observe", "Observe", "when shot.done and i < len(paintings) - 1 / i = i + 1") in edges
    assert ("Observe", "Observe", "timeout / i = (i + 1) % len(paintings)") in edges
    assert ("Pause", "H", "when free(viewpoint)") in edges
    assert len(edges) == 6  # 5 transitions + the initial arrow
    (cluster,) = [s for s in g.get_subgraphs()]
    title = label(cluster)
    assert title.startswith("machine ObservePaintings(camera, paintings: list, distance: number")
    assert "priority 1.0 + 0.1 * i" in title and "resources viewpoint" in title


def test_dot_regions_are_clusters_and_marks_are_drawn(program) -> None:
    g = dot_graph(to_dot(program, "Surveillance"))
    clusters = all_clusters(g)
    assert "cluster_Surveillance/Patrol" in clusters
    assert {"cluster_Surveillance/Patrol/legs", "cluster_Surveillance/Patrol/eyes"} <= set(clusters)
    nodes = all_nodes(g)
    resting = nodes["Surveillance/Patrol/legs/Resting"]
    assert "bold" in resting.get("style") and "«uninterruptible»" in label(resting)
    blink = nodes["Surveillance/Patrol/eyes/Blink"]
    assert "«adaptation for vision»" in label(blink)
    edges = {label(e): e for e in all_edges(g)}
    out_of_patrol = edges["on intruder / alarm = true; hold = start Hold(seconds=2) priority 3"]
    assert out_of_patrol.get("ltail").strip('"') == "cluster_Surveillance/Patrol"
    assert "after 30s prefer 0.3" in edges
    assert "on glimpse when event[0] not in seen and confidence >= 0.5 / target = event[0]" in edges


def test_dot_of_whole_program_has_every_machine(program) -> None:
    g = dot_graph(to_dot(program))
    titles = [label(s).splitlines()[0] for s in g.get_subgraphs()]
    assert [t.split("(")[0] for t in titles] == [
        "machine ObservePaintings",
        "machine Hold",
        "machine Surveillance",
    ]


def test_unknown_machine_is_a_clear_error(program) -> None:
    with pytest.raises(GraphError, match="no machine 'Nope' \\(machines: ObservePaintings"):
        to_dot(program, "Nope")
    with pytest.raises(GraphError):
        to_mermaid(program, "Nope")


def test_labels_with_quotes_and_backslashes_stay_valid_dot() -> None:
    text = (
        'machine Q\n    var s = ""\n    initial state A\n'
        '        -> A when s == "say \\"hi\\" \\\\ {x}; #1" do s = "<b>"\n'
    )
    program = compile_source(text, "q.hpts")
    g = dot_graph(to_dot(program))
    (edge,) = [e for e in all_edges(g) if "when" in label(e)]
    assert label(edge) == 'when s == "say \\"hi\\" \\\\ {x}; #1" / s = "<b>"'
    mermaid = to_mermaid(program)
    line = next(ln for ln in mermaid.splitlines() if "when" in ln)
    assert ";" not in line.replace("#59;", "").replace("#quot;", "").replace("#35;", "").replace(
        "#lt;", ""
    ).replace("#gt;", "").replace("#123;", "").replace("#125;", "")
    assert "#lt;b#gt;" in line and "#quot;" in line


def test_mermaid_state_diagram(program) -> None:
    text = to_mermaid(program, "Surveillance")
    lines = text.splitlines()
    assert lines[0] == "stateDiagram-v2"
    assert text.count("{") == text.count("}")
    declared = set(re.findall(r'^\s*state "[^"]*" as (\w+)$', text, re.M))
    used = set()
    for a, b in re.findall(r"^\s*(\S+) --> (\S+)", text, re.M):
        used |= {a, b} - {"[*]"}
    assert used <= declared, used - declared
    assert "Surveillance__Patrol__eyes__Blink" in declared
    # the two regions of Patrol are separated by `--`, inside Patrol's block
    block = text[text.index("state Surveillance__Patrol {") :]
    assert (
        block.index("__legs__Walking")
        < block.index("\n            --\n")
        < block.index("__eyes__Scanning")
    )
    assert "[*] --> Surveillance__Patrol__legs__Walking" in text
    assert "Surveillance__Report --> [*]" in text
    assert re.search(r"Fixating --> \S+Scanning : when gaze.impossible prefer 0.5", text)
    assert "class Surveillance__Patrol__eyes__Blink adaptation" in text
    assert "class Surveillance__Patrol__legs__Resting uninterruptible" in text
    assert "priority 2.0 if alarm else 0.5 + confidence / 2" in text
    assert "confidence #gt;= 0.5" in text  # HTML-ish characters as entities


JUMPS = """
machine M
    resources r
    var x = 0
    initial state Work
        region A
            initial state A1
                -> A2 on go
            state A2
                -> Done on finish
        region B
            initial state B1
                -> B2 on go
            state B2
        -> Call on ring
    state Call
        -> resume shallow Work on hangup
        -> resume deep Work on back
        -> A2, B2 on jump
        -> internal on ping do x = 1
    final state Done
    adaptation state Pause
        -> resume when free(r)
"""


def _cluster_nodes(g, name: str) -> set[str]:
    """Names of the nodes declared inside the cluster ``name`` (at any depth)."""
    for sub in g.get_subgraphs():
        if sub.get_name().strip('"') == name:
            return set(all_nodes(sub))
        found = _cluster_nodes(sub, name)
        if found:
            return found
    return set()


def test_dot_draws_cross_region_multi_target_history_and_internal_edges() -> None:
    g = dot_graph(to_dot(compile_source(JUMPS, "j.hpts")))
    edges = {(e.get_source().strip('"'), e.get_destination().strip('"'), label(e))
             for e in all_edges(g)}
    # leaving the composite from an inner state; one edge per target of `-> A2, B2`
    assert ("M/Work/A/A2", "M/Done", "on finish") in edges
    assert ("M/Call", "M/Work/A/A2", "on jump") in edges
    assert ("M/Call", "M/Work/B/B2", "on jump") in edges
    # history of the composite Work: shallow H and deep H*, drawn inside Work
    assert ("M/Call", "M/Work/H", "on hangup") in edges
    assert ("M/Call", "M/Work/H*", "on back") in edges
    inside = _cluster_nodes(g, "cluster_M/Work")
    assert {"M/Work/H", "M/Work/H*"} <= inside and "M/H" not in inside
    nodes = all_nodes(g)
    assert label(nodes["M/Work/H*"]) == "H*" and label(nodes["M/Work/H"]) == "H"
    assert ("M/Pause", "M/H", "when free(r)") in edges  # the adaptation resume, as before
    assert ("M/Call", "M/Call", "internal on ping / x = 1") in edges
    # the far end of a cross-region edge stays in its own cluster
    assert "M/Done" not in inside and "M/Work/A/A2" in _cluster_nodes(g, "cluster_M/Work/A")


def test_mermaid_draws_cross_region_multi_target_and_history_edges() -> None:
    text = to_mermaid(compile_source(JUMPS, "j.hpts"))
    lines = [x.strip() for x in text.splitlines()]
    assert "M__Work__A__A2 --> M__Done : on finish" in lines
    assert "M__Call --> M__Work__A__A2 : on jump" in lines
    assert "M__Call --> M__Work__B__B2 : on jump" in lines
    assert "M__Call --> M__Work__H : on hangup" in lines
    assert "M__Call --> M__Work__Hdeep : on back" in lines
    assert 'state "H*" as M__Work__Hdeep' in lines
    work = text[text.index("state M__Work {"):]
    assert 'state "H*" as M__Work__Hdeep' in work[:work.index("\n        }")]
    assert "M__Call --> M__Call : internal on ping / x = 1" in lines
