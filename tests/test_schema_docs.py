"""data_schema/README.md's label tables are the schema's (`polyshear.schema.label_table`)."""

import re

import pytest

from polyshear import schema


@pytest.mark.parametrize("name", ["trajectory", "results"])
def test_the_readme_label_table_is_generated_from_the_schema(name):
    text = (schema.SCHEMA_DIR / "README.md").read_text()
    found = re.search(rf"<!-- label table: {name} [^\n]*-->\n(.*?)\n<!-- end label table: {name} -->", text, re.S)
    assert found, f"no label table for {name} in data_schema/README.md"
    assert found.group(1) == schema.label_table(name), "regenerate it with polyshear.schema.label_table"


def test_every_variable_has_a_row_with_its_long_name():
    table = schema.label_table("results")
    for var, rule in schema.variable_rules("results").items():
        assert f"| `{var}` |" in table and rule["attrs"].get("long_name", "") in table
