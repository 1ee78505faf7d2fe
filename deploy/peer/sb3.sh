#!/usr/bin/env bash
# Provides Stable-Baselines3 and the PyTorch it runs on, for
# deploy/peer/sb3_ppo.py (the peer_sb3_env_steps_to_target line of
# deploy/bench.sh: a peer's PPO on our task), and prints its folder on
# stdout, nothing else; progress goes to stderr. Use it on PYTHONPATH with
# `python3 -S` (no site-packages, so only these pinned packages are seen),
# after grasp_env's and Gymnasium's folders (deploy/python.sh prints both).
#
# - The folder is a per-user cache outside the repository,
#   ${XDG_CACHE_HOME:-$HOME/.cache}/grasp/sb3-2.9.2-cpXY (XY: the python3
#   running this); a complete folder is reused without any download.
# - PyPI has no CPU-only PyTorch for Linux: its torch 2.13.0 is built with
#   CUDA 13 and links NVIDIA's libraries, which come from PyPI too. On a
#   machine without a GPU it runs on the CPU (torch.cuda.is_available() is
#   False), exactly as a CPU build would for SB3's small networks. So the
#   first run installs torch 2.13.0 (the version our libtorch is,
#   deploy/libtorch.sh), the NVIDIA libraries its shared objects name as
#   NEEDED, its Python dependencies and stable-baselines3 2.9.2, every one pinned
#   by version and sha256, with pip --require-hashes --no-deps
#   (deploy/cache.sh's grasp_pip_cache): about 2.4 GB to download, 4 GB on
#   disk. Left out of torch's declared dependencies: triton (torch.compile's
#   GPU code generator, 190 MB), cuda-bindings, cuda-toolkit,
#   cuda-pathfinder and nvidia-nvtx (CUDA's Python bindings and profiler
#   markers), none of which `import torch` or SB3's PPO loads.
# - Safe to interrupt and to run concurrently (deploy/cache.sh).
set -euo pipefail

grasp_script=sb3.sh
# shellcheck source=deploy/cache.sh
source "$(dirname "${BASH_SOURCE[0]}")/../cache.sh"

# Gymnasium and its dependencies are deploy/python/gymnasium.sh's (one pin
# of each): the folder is used after it on PYTHONPATH, and the check below
# imports SB3 with both.
gymnasium="$("$(dirname "${BASH_SOURCE[0]}")/../python/gymnasium.sh")"
grasp_pip_cache sb3 2.9.2 "Stable-Baselines3 2.9.2 with PyTorch 2.13.0" "2.4 GB" \
  "Stable-Baselines3" "PyTorch" \
  "import sys; sys.path.append('$gymnasium'); import torch, stable_baselines3; assert torch.__version__.startswith('2.13.0'); torch.ones(2).sum()" <<'REQ'
torch==2.13.0 \
  --hash=sha256:60fcdcb2f3876e21146cb4524ef06397d727ca9ad5f020818547e25075fe3cb7 \
  --hash=sha256:796633c4cdf0fe2cdced72d8f88f22e73dbcfce83132763162f6d4bff13b820b \
  --hash=sha256:a3a9a21312872af8a26950b2c15680335a386a1f56ed03e780653d78b9607e9e \
  --hash=sha256:49f1ea385c754e54919408a9bb3b5a72b0b755bbe2c916c1d6f70afbec4908a2
nvidia-cudnn-cu13==9.20.0.48 \
  --hash=sha256:0c45dd8eeb50b603f07995b1b300c62ffe6a1980482b82b3bcf94a4ca9d49304
nvidia-cusparselt-cu13==0.8.1 \
  --hash=sha256:786ce87568c303fadb5afcc7102d454cd3040d75f6f8626f5db460d1871f4dd0
nvidia-nccl-cu13==2.29.7 \
  --hash=sha256:edd81538446786ec3b73972543e53bb43bcaf0bfc8ef76cb679fcc390ffe136d
nvidia-nvshmem-cu13==3.4.5 \
  --hash=sha256:290f0a2ee94c9f3687a02502f3b9299a9f9fe826e6d0287ee18482e78d495b80
nvidia-cublas==13.1.1.3 \
  --hash=sha256:37936a16db8fe4ac1f065c2139360608a543a09275cb1a1af612e08cfa065436
nvidia-cuda-cupti==13.0.85 \
  --hash=sha256:4eb01c08e859bf924d222250d2e8f8b8ff6d3db4721288cf35d14252a4d933c8
nvidia-cuda-nvrtc==13.0.88 \
  --hash=sha256:ad9b6d2ead2435f11cbb6868809d2adeeee302e9bb94bcf0539c7a40d80e8575
nvidia-cuda-runtime==13.0.96 \
  --hash=sha256:7f82250d7782aa23b6cfe765ecc7db554bd3c2870c43f3d1821f1d18aebf0548
nvidia-cufft==12.0.0.61 \
  --hash=sha256:6c44f692dce8fd5ffd3e3df134b6cdb9c2f72d99cf40b62c32dde45eea9ddad3
nvidia-cufile==1.15.1.6 \
  --hash=sha256:08a3ecefae5a01c7f5117351c64f17c7c62efa5fffdbe24fc7d298da19cd0b44
nvidia-curand==10.4.0.35 \
  --hash=sha256:1aee33a5da6e1db083fe2b90082def8915f30f3248d5896bcec36a579d941bfc
nvidia-cusolver==12.0.4.66 \
  --hash=sha256:0a759da5dea5c0ea10fd307de75cdeb59e7ea4fcb8add0924859b944babf1112
nvidia-cusparse==12.6.3.3 \
  --hash=sha256:2b3c89c88d01ee0e477cb7f82ef60a11a4bcd57b6b87c33f789350b59759360b
stable_baselines3==2.9.2 \
  --hash=sha256:0b7db1789bea31d43b3e9be4f88abf639549b587f2bf2a2461ee9d3d77c68e96
fsspec==2026.9.0 \
  --hash=sha256:8dd6e646e99ea382bd85f97a45e6b526a442d79423a7dc673f1e2756d05fcb5f
networkx==3.6.1 \
  --hash=sha256:d47fbf302e7d9cbbb9e2555a0d267983d2aa476bac30e90dfbe5669bd57f3762
sympy==1.14.0 \
  --hash=sha256:e091cc3e99d2141a0ba2847328f5479b05d94a6635cb96148ccb3f34671bd8f5
filelock==4.7.0 \
  --hash=sha256:4683ff145006a0a568ae9ebcacedab5b7c36974ff1852beb8d24eb543b68769b
jinja2==3.1.6 \
  --hash=sha256:85ece4451f492d0c13c5dd7c13a64681a86afae63a5f347908daf103ce6d2f67
markupsafe==3.0.4 \
  --hash=sha256:6da83a088f8ef93b2d483a8232a4dbf4d69d3d8496b568a03c56becac43e1808 \
  --hash=sha256:8e124f974786f831d6043728e38296969d3579db8896fe004682f5758e613581 \
  --hash=sha256:434139499bb20b502ed3baa1f169e618f924a97e7a777fea1a49446d80106cf6 \
  --hash=sha256:a8e9f292fcda89b324f2f5c91d13f1424a153e40fc2756f38ee23b15835ff300
mpmath==1.3.0 \
  --hash=sha256:a0b2b9fe80bbcd81a6647ff13108738cfb482d481d826cc0e02f5b35e5c88d2c
nvidia-nvjitlink==13.5.79 \
  --hash=sha256:a5921ccc7a3b110952e60bfac6b4886d296f526d51c07beeef7e51113651dcf0
REQ
