#!/usr/bin/env python3
"""Checks that AVE's libraries depend downward only, from CMake's file API.

    tools/check_layers.py BUILD_DIR [--layers tools/layers.txt] [--configure SOURCE_DIR [-D...]]

BUILD_DIR must have been configured with a CMake file-API query (.cmake/api/v1/query/codemodel-v2,
which CMake reads before it configures); with --configure the script writes the query and
configures SOURCE_DIR into BUILD_DIR itself (Ninja, extra -D options passed on). The layers file lists, one per line, a layer number and
a folder of the source tree (`2 fusion/`): a target belongs to the layer of the longest folder
that holds its CMakeLists.txt. Two rules, each violation printed as one line:

  up-edge   a target links (or depends on) a target of a higher layer;
  peek      a target's include path reaches into another module's folder without linking that
            module (directly or through its dependencies).

and one name per room: a module is its folder. For a library in folder F (say fusion/orientation
or ave/world/osm; M is F without a leading "ave/"):

  name      the target is not ave_M with "/" as "_" (ave_fusion_orientation, ave_world_osm);
  header    a public header is not under F/include/F/, so its include line would not say F/...;
  namespace a public header opens an ave namespace other than ave::M with "/" as "::" (or one
            nested in it), other than to forward-declare another module's types.

Targets in no listed folder (tests, benchmarks, fuzzers) may use anything; a library or program
in no listed folder is itself a violation ("unplaced"), so a new module has to take a layer.
Exit status: 0 clean, 1 violations, 2 bad input (names the file).
"""
import argparse
import glob
import json
import os
import re
import subprocess
import sys


def fail_input(message):
    print(f"check_layers: {message}", file=sys.stderr)
    sys.exit(2)


def read_json(path):
    try:
        with open(path, encoding="utf-8") as f:
            return json.load(f)
    except (OSError, ValueError) as e:
        fail_input(f"{path}: {e}")


def read_layers(path):
    layers = []
    try:
        with open(path, encoding="utf-8") as f:
            for number, line in enumerate(f, 1):
                line = line.split("#", 1)[0].strip()
                if not line:
                    continue
                parts = line.split()
                if len(parts) != 2 or not parts[0].isdigit():
                    fail_input(f"{path}:{number}: expected 'LAYER FOLDER', got {line!r}")
                layers.append((int(parts[0]), parts[1].rstrip("/")))
    except OSError as e:
        fail_input(f"{path}: {e}")
    return layers


def layer_of(folder, layers):
    """(layer, listed folder) of the longest listed folder holding `folder`, or None."""
    best = None
    for layer, prefix in layers:
        if folder == prefix or folder.startswith(prefix + "/"):
            if best is None or len(prefix) > len(best[1]):
                best = (layer, prefix)
    return best


def load_targets(build_dir):
    replies = sorted(glob.glob(os.path.join(build_dir, ".cmake", "api", "v1", "reply", "index-*.json")))
    if not replies:
        fail_input(f"{build_dir}: no CMake file-API reply (configure with the codemodel-v2 query)")
    index = read_json(replies[-1])
    reply_dir = os.path.dirname(replies[-1])
    codemodel = None
    for obj in index.get("objects", []):
        if obj.get("kind") == "codemodel":
            codemodel = read_json(os.path.join(reply_dir, obj["jsonFile"]))
    if codemodel is None:
        fail_input(f"{replies[-1]}: no codemodel object")
    source_root = codemodel["paths"]["source"]
    config = codemodel["configurations"][0]
    targets = {}
    for ref in config["targets"]:
        t = read_json(os.path.join(reply_dir, ref["jsonFile"]))
        includes = set()
        for group in t.get("compileGroups", []):
            for inc in group.get("includes", []):
                includes.add(inc["path"])
        targets[t["id"]] = {
            "name": t["name"],
            "type": t["type"],
            "folder": t["paths"]["source"],
            "deps": [d["id"] for d in t.get("dependencies", [])],
            "includes": includes,
        }
    return source_root, targets


def closure(target_id, targets):
    seen, stack = set(), [target_id]
    while stack:
        for dep in targets[stack.pop()]["deps"]:
            if dep not in seen:
                seen.add(dep)
                stack.append(dep)
    return seen


def check(build_dir, layers_path):
    layers = read_layers(layers_path)
    source_root, targets = load_targets(build_dir)
    source_root = os.path.realpath(source_root)
    placed = {}
    for tid, t in targets.items():
        if t["type"] == "UTILITY":
            continue
        placed[tid] = layer_of(t["folder"], layers)
    # Module folders own their include paths: the folder of each placed target (several targets
    # may share one, e.g. a library and its program).
    module_folders = {}
    for tid, t in targets.items():
        if placed.get(tid):
            module_folders.setdefault(t["folder"], set()).add(tid)
    problems = []
    for tid, t in sorted(targets.items(), key=lambda kv: kv[1]["name"]):
        if tid not in placed or t["folder"].split("/")[0] in ("tests", "bench"):
            continue
        mine = placed[tid]
        if mine is None:  # utility targets were left out of `placed` above
            problems.append(f"unplaced  {t['name']} ({t['folder']}/) is in no folder of {layers_path}")
            continue
        for dep in t["deps"]:
            theirs = placed.get(dep)
            if theirs is not None and theirs[0] > mine[0]:
                d = targets[dep]
                problems.append(f"up-edge   {t['name']} (layer {mine[0]}, {t['folder']}/) -> {d['name']} "
                                f"(layer {theirs[0]}, {d['folder']}/)")
        linked = closure(tid, targets) | {tid}
        for inc in sorted(t["includes"]):
            real = os.path.realpath(inc)
            if not real.startswith(source_root + os.sep):
                continue
            rel = os.path.relpath(real, source_root)
            owner_folder = None
            for folder in module_folders:
                if rel == folder or rel.startswith(folder + "/"):
                    if owner_folder is None or len(folder) > len(owner_folder):
                        owner_folder = folder
            if owner_folder is None or module_folders[owner_folder] & linked:
                continue
            names = ", ".join(sorted(targets[o]["name"] for o in module_folders[owner_folder]))
            problems.append(f"peek      {t['name']} ({t['folder']}/) includes {rel}/ of {names} without linking it")
    return problems + check_names(source_root, targets, placed)


def module_names(folder):
    """(target, namespace) that the module in `folder` must have."""
    module = folder[4:] if folder.startswith("ave/") else folder
    return "ave_" + module.replace("/", "_"), "ave::" + module.replace("/", "::")


def strip_comments(text):
    return re.sub(r'//[^\n]*|/\*.*?\*/|"(?:\\.|[^"\\\n])*"', " ", text, flags=re.S)


def namespace_blocks(text):
    """(name, body) of each `namespace a::b {` opened at file level."""
    blocks = []
    for match in re.finditer(r'(?m)^\s*namespace\s+(ave(?:::\w+)*)\s*\{', text):
        depth, i = 1, match.end()
        while i < len(text) and depth:
            depth += {"{": 1, "}": -1}.get(text[i], 0)
            i += 1
        blocks.append((match.group(1), text[match.end():i - 1]))
    return blocks


def only_forward_declarations(body):
    return re.fullmatch(r'(\s*(?:template\s*<[^>]*>\s*)?(?:class|struct|enum\s+class|enum)\s+\w+(?:\s*:\s*[\w:]+)?\s*;)*\s*', body) is not None


def check_names(source_root, targets, placed):
    problems = []
    for tid, t in sorted(targets.items(), key=lambda kv: kv[1]["name"]):
        folder = t["folder"]
        if not placed.get(tid) or folder == "." or not t["type"].endswith("_LIBRARY"):
            continue
        target, namespace = module_names(folder)
        if t["name"] != target:
            problems.append(f"name      {t['name']} ({folder}/) must be called {target}")
        include_root = os.path.join(source_root, folder, "include")
        for dirpath, _, files in os.walk(include_root):
            for name in sorted(files):
                path = os.path.join(dirpath, name)
                rel = os.path.relpath(path, source_root)
                if not os.path.relpath(path, include_root).startswith(folder + "/"):
                    problems.append(f"header    {rel} of {t['name']} is not under {folder}/include/{folder}/")
                try:
                    with open(path, encoding="utf-8") as f:
                        text = strip_comments(f.read())
                except (OSError, UnicodeDecodeError) as e:
                    fail_input(f"{rel}: {e}")
                for ns, body in namespace_blocks(text):
                    if ns == namespace or ns.startswith(namespace + "::") or only_forward_declarations(body):
                        continue
                    problems.append(f"namespace {rel} of {t['name']} opens {ns}, not {namespace}")
    return problems


def configure(source_dir, build_dir, defines):
    query = os.path.join(build_dir, ".cmake", "api", "v1", "query")
    os.makedirs(query, exist_ok=True)
    open(os.path.join(query, "codemodel-v2"), "w").close()
    command = ["cmake", "-S", source_dir, "-B", build_dir, "-G", "Ninja"] + [f"-D{d}" for d in defines]
    result = subprocess.run(command, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    if result.returncode != 0:
        print(result.stdout)
        fail_input(f"{source_dir}: cmake configure into {build_dir} failed (exit {result.returncode})")


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("build_dir")
    parser.add_argument("--layers", default=os.path.join(os.path.dirname(os.path.abspath(__file__)), "layers.txt"))
    parser.add_argument("--configure", metavar="SOURCE_DIR", help="configure SOURCE_DIR into BUILD_DIR first")
    parser.add_argument("-D", dest="defines", action="append", default=[], help="with --configure: a cache entry")
    args = parser.parse_args()
    if args.configure:
        configure(args.configure, args.build_dir, args.defines)
    problems = check(args.build_dir, args.layers)
    for p in problems:
        print(p)
    if problems:
        print(f"check_layers: {len(problems)} violation(s) of {args.layers}", file=sys.stderr)
        return 1
    print(f"check_layers: every dependency and include path of {args.build_dir} runs downward, "
          "and every module's target, headers and namespace are named after its folder")
    return 0


if __name__ == "__main__":
    sys.exit(main())
