"""The strict dictionary reader: what OpenFOAM forgives (a missing ';', a repeated key) is reported."""

from __future__ import annotations

from granuflow.cfdem import foam

HEAD = "FoamFile { version 2.0; format ascii; class dictionary; object t; }\n"


def test_reads_entries_lists_subdicts_and_parenthesised_words():
    p = foam.parse_text(HEAD + 'a 1;\nforceModels ( DiFeliceDrag Archimedes );\nsub { div(phi,U) Gauss linear; }\n'
                        'laplacian((1|A(U)),p) Gauss linear corrected;\nv List<scalar> 3(1 2 3);\n'
                        '"(twoWayMPIProps|M2MProps)" { liggghtsPath "../DEM/in"; }\nfluxRequired { p ; }\n')
    assert p.issues == []
    r = p.root
    assert r.word("a") == "1"
    assert r.words("forceModels") == ["(", "DiFeliceDrag", "Archimedes", ")"]
    assert r.words("sub/div(phi,U)") == ["Gauss", "linear"]
    assert r.words("laplacian((1|A(U)),p)") == ["Gauss", "linear", "corrected"]
    assert r.words("v") == ["List<scalar>", "3", "(", "1", "2", "3", ")"]
    assert r.word('"(twoWayMPIProps|M2MProps)"/liggghtsPath') == "../DEM/in"
    assert r.words("fluxRequired/p") == []


def test_missing_semicolon_ends_the_entry_at_its_line_and_is_reported():
    p = foam.parse_text(HEAD + "modelType B\ncouplingInterval 100;\n")
    assert [i.key for i in p.issues] == ["modelType"]
    assert "missing ';'" in p.issues[0].message and "couplingInterval" in p.issues[0].message
    assert p.root.word("modelType") == "B" and p.root.word("couplingInterval") == "100"


def test_missing_semicolon_before_brace_and_at_end_of_file():
    p = foam.parse_text(HEAD + "d { alphaMin 0.3\n}\nlast 1")
    assert [(i.key, i.message) for i in p.issues] == [("d/alphaMin", "missing ';' before '}'"),
                                                      ("last", "missing ';' at end of file")]


def test_a_value_continued_on_the_next_line_is_not_a_missing_semicolon():
    p = foam.parse_text(HEAD + "value\n    uniform (0 0 0);\ninternalField nonuniform List<scalar>\n2\n(\n1\n2\n)\n;\n")
    assert p.issues == []
    assert p.root.words("value") == ["uniform", "(", "0", "0", "0", ")"]


def test_repeated_key_reported_per_scope():
    p = foam.parse_text(HEAD + "a 1;\nb { a 2; }\na 3;\n")
    assert [(i.key, i.line) for i in p.issues] == [("a", 4)]
    assert "repeated key (first at line 2)" in p.issues[0].message


def test_unbalanced_braces_and_quotes():
    assert "missing '}'" in foam.parse_text(HEAD + "d { a 1;\n").issues[0].message
    assert "too many closing" in foam.parse_text(HEAD + "a 1;\n}\n").issues[0].message
    assert "unclosed quote" in foam.parse_text(HEAD + 'a "x;\n').issues[0].message


def test_macros_and_includes_resolved(tmp_path):
    (tmp_path / "inc").write_text("b 2;\n")
    (tmp_path / "d").write_text(HEAD + 'internalField uniform 10;\n#include "inc"\n'
                                'boundaryField { ".*" { type zeroGradient; value $internalField; } }\n')
    p = foam.parse(tmp_path / "d")
    assert p.issues == []
    assert p.root.word("b") == "2"
    assert p.root.words('boundaryField/".*"/value') == ["uniform", "10"]
    assert "cannot open include" in foam.parse_text(HEAD + '#include "nowhere"\n', tmp_path / "x").issues[0].message


def test_same_value_compares_numbers_as_numbers():
    assert foam.same_value(["2.0", "(", "1e-06", ")"], ["2", "(", "0.000001", ")"])
    assert not foam.same_value(["B"], ["B", "couplingInterval", "100"])
    assert not foam.same_value(["off"], ["no"])


def test_openfoam_own_includes_are_left_to_openfoam():
    p = foam.parse_text(HEAD + "functions\n{\n    #includeFunc residuals\n}\n#includeEtc \"caseDicts/setConstraintTypes\"\na 1;\n")
    assert p.issues == [] and p.root.word("a") == "1"
