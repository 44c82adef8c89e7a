#!/usr/bin/env bash
# The Python references russ is checked against (test-time tools only; neither the C++ build nor scripts/test.sh
# needs them): Hugging Face tokenizers and transformers (GGUF loading, apply_chat_template), PyPI's gguf
# (dequantisation) and llama-cpp-python (llama.cpp itself, built from source by pip), installed into a virtual
# environment over Debian's python3 (its python3-torch 1.13 serves transformers). Idempotent.
# Usage: scripts/reference_env.sh [VENV]   (default .venv-ref; then scripts/make_pretrained_fixtures.py)
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
venv="${1:-$here/.venv-ref}"
# transformers 4.46 is the last release that runs on torch 1.13 (Debian 12's); tokenizers follows its pin.
pins=(transformers==4.46.3 tokenizers==0.20.3 accelerate==1.1.1 gguf==0.19.0 jinja2==3.1.6)
if [ ! -x "$venv/bin/python" ]; then
  /usr/bin/python3 -m venv --system-site-packages "$venv"
fi
"$venv/bin/python" -m pip install --quiet --disable-pip-version-check "${pins[@]}"
if ! "$venv/bin/python" -c "import llama_cpp" 2>/dev/null; then
  echo "reference env: building llama-cpp-python (llama.cpp from source; several minutes on 2 cores)"
  CMAKE_ARGS="-DGGML_NATIVE=ON -DLLAMA_BUILD_TESTS=OFF -DLLAMA_BUILD_EXAMPLES=OFF -DLLAMA_BUILD_TOOLS=OFF -DLLAMA_BUILD_SERVER=OFF" CMAKE_BUILD_PARALLEL_LEVEL=2 \
    "$venv/bin/python" -m pip install --quiet --disable-pip-version-check --no-cache-dir llama-cpp-python==0.3.36
fi
"$venv/bin/python" - <<'PY'
import gguf, tokenizers, torch, transformers, llama_cpp
print("reference env: torch", torch.__version__, "transformers", transformers.__version__, "tokenizers",
      tokenizers.__version__, "gguf", getattr(gguf, "__version__", "?"), "llama_cpp", llama_cpp.__version__)
PY
