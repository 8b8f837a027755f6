"""Write cpp_runtime/include/fabgen/world.hpp from fabgen's world kinds (run it after adding a kind; the test
suite checks that the committed file is current).

    python scripts/generate_cpp_world.py
"""

from pathlib import Path

from fabgen.codegen.render import render_cpp_world

OUT = Path(__file__).resolve().parents[1] / "cpp_runtime" / "include" / "fabgen" / "world.hpp"

if __name__ == "__main__":
    OUT.write_text(render_cpp_world())
    print(f"wrote {OUT}")
