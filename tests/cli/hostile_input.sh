#!/usr/bin/env bash
# The catalogue of bad input (issue #38): each case makes its input at test time in a sandbox of
# its own, runs one icomp command there (a bad collection: inspect, then build) and checks
#   - the exit code (0, 1 or 2: never a crash, never a hang — every command runs under a timeout
#     and a 4 GiB memory limit); inspect's and build's must both be the case's,
#   - the words its message must contain (stderr, or stdout for inspect's report; case-insensitive),
#   - that nothing in the sandbox changed except under the paths the case allows the command to
#     write (its --out): no file of the "user's" removed or altered, nothing written elsewhere, no
#     debris (lock files, .tmp-/.old- folders) left behind,
#   - that no file named ESCAPED* appeared anywhere under the work folder.
# Usage: hostile_input.sh <icomp> <work dir> <source dir> [--shard I/N] [case ...]   (no case: all;
#        --shard I/N: only the catalogue's rows I, I+N, I+2N, … counted from 0, so N runs with a
#        work folder each share the catalogue; ctest runs it as cli.hostile_input.1 … .N)
#        hostile_input.sh --table     the catalogue as the markdown table docs/reliability.md holds
set -uo pipefail

# name | what the input is | exit | words the message holds ("-": none)
catalogue=(
  "label_escapes_labels_file|a label \`/../../../../../../ESCAPED\` in a _labels.txt|0|-"
  "label_escapes_rename|a manifest rename to \`../../../../../../ESCAPED\`|0|-"
  "label_control_character|a label name holding an escape character (\\\\x1b)|1|control character;creature_00_labels.txt:"
  "label_not_utf8|a label name with bytes that are not UTF-8|1|not UTF-8;creature_00_labels.txt:"
  "label_escapes_obj_group|an OBJ group named /../../../../../../ESCAPED (the mesh files alone)|0|-"
  "label_nul_byte|a label name holding a NUL byte (every file name would end there)|1|control character;creature_00_labels.txt:"
  "label_too_long|a 100,000-byte label name (the message cuts it)|1|longer than 256 bytes"
  "rename_to_control_character|a manifest rename to a name with a newline|1|rename;control character"
  "same_file_name_two_folders|a/m.off and b/m.off in one manifest|0|-"
  "same_file_listed_twice|one mesh file listed twice in the manifest|0|-"
  "same_stem_two_formats|m.off and m.obj in one plain folder|0|-"
  "out_holds_foreign_kit_json|--out a folder with a thesis, a src/ folder and a file named kit.json|1|not written by icomp;--force"
  "out_holds_user_file|--out a folder with one file of the user's|1|not written by icomp"
  "out_is_collection_forced|--out the collection folder itself, with --force|1|which this run reads"
  "out_is_parent_of_collection_forced|--out . (the collection's parent), with --force|1|which this run reads"
  "out_is_a_file|--out names an existing file|1|is not a folder"
  "out_is_root|--out /|1|not a folder icomp can write"
  "out_trailing_slash|--out kit/ (twice: the second replaces the first)|0|-"
  "out_trailing_dot|--out kit/.|0|-"
  "out_previous_kit_replaced|--out a kit icomp wrote before|0|-"
  "out_old_kit_without_marker|--out a kit.json folder from before the marker, no --force|1|not written by icomp"
  "out_leftover_tmp|a kit.tmp-<pid> folder a killed build left beside --out|0|-"
  "out_leftover_old_restored|only kit.old-<pid> is left (killed between two renames)|0|-"
  "out_foreign_tmp_name_kept|a folder of the user's named kit.tmp-123 (no kit in it)|0|-"
  "out_locked|--out locked by another running build|1|another icomp run"
  "mesh_is_folder|a manifest mesh entry that is a folder|1|is a folder;dir.off"
  "mesh_is_fifo|a manifest mesh entry that is a FIFO (would block forever)|1|not a regular file;pipe.off"
  "options_is_folder|--options a folder|1|is a folder"
  "options_is_dev_zero|--options /dev/zero (would never end)|1|not a regular file"
  "kit_json_is_folder|assemble a kit whose kit.json is a folder|1|is a folder"
  "kit_component_escapes|assemble a kit whose component file is ../../../../../etc/passwd|1|not a path inside the kit folder"
  "kit_component_absolute|assemble a kit whose component file is /etc/passwd|1|not a path inside the kit folder"
  "assemble_out_is_folder|assemble --out names a folder|1|is a folder"
  "assemble_out_exists|assemble --out names an existing file, no --force|1|exists;--force"
  "assemble_force_replaces|assemble --force over an earlier chimera|0|-"
  "heatmap_trailing_slash|eval --heatmap hm/|0|-"
  "heatmap_foreign_folder|eval --heatmap a folder with a file of the user's|1|not written by icomp"
  "off_vertex_count_huge|an OFF whose header claims 10^12 vertices, 29 bytes following|1|header claims 1000000000000 vertices;creature_00.off:2"
  "off_truncated|an OFF cut off in the middle of its vertices|1|found end of file;creature_00.off:"
  "off_nan_coordinate|an OFF vertex \`nan 0 0\`|1|vertex 0 has a non-finite coordinate;creature_00.off:3"
  "off_inf_coordinate|an OFF vertex \`0 inf 0\`|1|vertex 0 has a non-finite coordinate;creature_00.off:3"
  "off_face_index_out_of_range|an OFF face naming vertex #V, one past the last|1|face 0 has index 3824 but the mesh has 3824 vertices"
  "obj_face_index_out_of_range|an OBJ face naming vertex 4 of 3|1|face 1 has index 4 but the mesh has 3 vertices;m.obj:5"
  "mesh_empty_file|an empty mesh file|1|empty file;creature_00.off"
  "ply_index_huge|an ASCII PLY face naming vertex 1e300 (the message once converted it to int64: undefined behaviour)|1|face 0 has index 1e+300 but the mesh has 3 vertices;m.ply:13"
  "ply_list_length_huge|a binary PLY face whose vertex list claims 2^32−1 items|1|claims 4294967295 items;creature_00.ply"
  "stl_count_larger|a binary STL whose header claims 100 triangles more than it holds|1|header claims 7744 triangles but the file holds 7644"
  "stl_count_smaller|a binary STL whose header claims 100 triangles fewer than it holds (the rest would be dropped unseen)|1|header claims 7544 triangles but the file holds 7644"
  "glb_chunk_past_end|a GLB whose BIN chunk length runs 1 MiB past the end of the file|1|BIN Chunk data length exceeds the GLB size;creature_00.glb"
  "labels_face_out_of_range|a _labels.txt naming face 99999 of 7644|1|face 99999 is out of range;creature_00_labels.txt:"
  "seg_too_few_lines|a .seg file 10 lines short of the mesh's faces|1|7634 labels for the 7644 faces;creature_00.seg"
  "labels_no_common_label|two meshes whose labels share none|1|no label in common with the other meshes"
  "plain_folder_fifo|a FIFO pipe.off in a plain folder: skipped, never opened|0|-"
  "plain_folder_dev_zero|a link zero.off to /dev/zero in a plain folder: skipped, never read|0|-"
  "gltf_buffer_uri_escapes|a .gltf buffer uri \`../../…/etc/passwd\` (the message shows neither its content nor its size)|1|not a path inside the glTF file's folder;creature_00.gltf"
  "gltf_buffer_uri_absolute|a .gltf buffer uri \`/etc/passwd\`|1|not a path inside the glTF file's folder;creature_00.gltf"
  "gltf_buffer_link_escapes|a .gltf buffer file that is a link to /etc/passwd|1|not a path inside the glTF file's folder;creature_00.gltf"
  "gltf_buffer_outside_allowed|a .gltf buffer uri ../../outside/creature_00.bin with --allow-outside: read and built|0|-"
  "gltf_buffer_file_inside|a .gltf whose buffer is a file in a folder beside it (allowed)|0|-"
  "gltf_extras_nested_deep|a .gltf primitive's extras nested 20,000 arrays deep (would overflow the stack)|1|JSON nested deeper than 64 levels;creature_00.gltf"
  "gltf_exponential_instancing|60 glTF nodes each listing the next twice: 2^60 instances of the mesh (would fill memory)|1|more than 10000000 triangles;creature_00.gltf"
  "glb_node_matrix_zero|a GLB node matrix of zeros: every vertex at one point|1|has all its vertices at one point;creature_00.glb"
  "off_all_vertices_one_point|an OFF whose vertices all lie at one point|1|has all its vertices at one point;creature_00.off"
  "coordinates_huge|every coordinate times 1e200 (squares overflow)|1|has coordinates up to 2.66735e+200;icomp computes with coordinates within"
  "coordinates_tiny|every coordinate times 1e-200 (squares vanish)|1|spans only 3.50331e-200;at least 1e-30"
  "transform_huge|a manifest transform scaling a mesh by 1e200|1|creature_00.off after its given transform has coordinates up to"
  "manifest_up_overflows|a manifest up vector [1e200, 1e200, 1e200], whose length overflows (it normalized to zero, and the given up was lost)|1|too long a vector;collection.json"
  "manifest_common_size_huge|manifest options.common_size 1e300|1|options.common_size must be a number from 1e-06 to 1e+06;collection.json"
  "manifest_common_size_tiny|manifest options.common_size 1e-300|1|options.common_size must be a number from 1e-06 to 1e+06;collection.json"
  "options_connector_size_zero|--options with connector size 0: the flag's message (the flag exits 2)|1|connector.size (--connector-size) must be a number from 0.001 to 10000;got 0;o.json"
  "options_weights_unknown_mesh|--options weights for a mesh id the collection lacks (would be dropped unseen)|1|weights of mesh;nosuch;no mesh of that id;creature_00, creature_01"
  "options_weights_wrong_count|--options 3 weights for a mesh of 3824 vertices|1|3 painted weights for 3824 vertices;creature_00.off"
  "manifest_mesh_outside|a manifest mesh entry ../../outside/m.off, leaving the manifest's folder|1|\"mesh\": \"../../outside/m.off\" is not a path inside the manifest's folder;--allow-outside"
  "manifest_mesh_absolute|a manifest mesh entry /etc/passwd (the message never quotes it)|1|\"mesh\": \"/etc/passwd\" is not a path inside the manifest's folder"
  "manifest_labels_link_outside|a manifest labels entry that is a link to a file outside the folder|1|\"labels\": \"link_labels.txt\" is not a path inside the manifest's folder"
  "manifest_outside_allowed|the ../ mesh entry with --allow-outside: read and built|0|-"
  "input_over_size_limit|--max-input-mb 1 and a 1.7 MB mesh in the collection|1|bytes, more than the 1048576 an input file may have;soup.off"
  "max_input_mb_zero|--max-input-mb 0|2|--max-input-mb needs a whole number of MiB from 1 to 65536"
  "off_65536_separate_triangles|an OFF of 65,536 separate triangles beside a creature: done in seconds, the soup gives no slot and is left out|0|left out of the 'torso' slots"
  "labels_fragmented_every_mesh|every mesh a soup of 16,000 separate triangles, halves labelled torso and head (matching 8,000 patches a label was quadratic: 94 s, 1.6 GB)|1|forms more than 64 separate patches;s1.off has 8000;left out of the 'torso' slots"
  "off_million_separate_triangles|an OFF of 1,000,000 separate triangles beside two creatures: inspected in seconds under 4 GiB (under sanitizers 125,000)|0|forms more than 64 separate patches;soup.off has"
  "off_extra_disconnected_piece|a separate tetrahedron labelled torso in one of three creatures: build leaves that creature out|0|left out of the 'torso' slots"
  "off_two_meshes_disconnected_pieces|two of five meshes each with a separate tetrahedron labelled torso: both left out after one failed run, not one run each|0|-"
)

if [ "${1:-}" = "--table" ]; then
  echo "| case | input | exit | the message says |"
  echo "|---|---|---|---|"
  for row in "${catalogue[@]}"; do
    IFS='|' read -r name what code words <<<"$row"
    [ "$words" = "-" ] && words="" || words="\"${words//;/\", \"}\""
    echo "| \`$name\` | $what | $code | $words |"
  done
  exit 0
fi

icomp=$1 work=$2 src=$3
shift 3
shard=0 shards=1
if [ "${1:-}" = "--shard" ]; then
  [[ "${2:-}" =~ ^([0-9]+)/([1-9][0-9]*)$ ]] && ((BASH_REMATCH[1] < BASH_REMATCH[2])) || { echo "--shard I/N with 0 <= I < N"; exit 2; }
  shard=${BASH_REMATCH[1]} shards=${BASH_REMATCH[2]}
  shift 2
fi
mkdir -p "$work"
base="$work/base"
if [ ! -s "$base/collection.json" ]; then
  rm -rf "$base"
  "$icomp" example "$base" --count 2 >/dev/null || { echo "icomp example failed"; exit 1; }
fi
# Two small creatures (256 faces: a head, a neck and a torso; named and listed as the example's), for
# the cases whose build or eval must succeed: what they check (names, paths, where the kit goes, which
# meshes are left out) does not depend on the shapes, and a build of the example's two takes 27 s under
# sanitizers, of these 0.6 s. The neck keeps a border when a case takes the torso away, so a floating
# piece is what the stages fail on, as in a creature (off_extra_disconnected_piece). Written again every
# run, as is the kit of them that cases starting from a previous kit copy (previous_kit_at).
small="$work/small" previous_kit="$work/previous_kit"
rm -rf "$small" "$previous_kit"
mkdir -p "$small"
node -e 'const fs=require("fs"),dir=process.argv[1],S=16,R=9;
  [[0.6,0.5,1.5],[0.7,0.55,1.2]].forEach(([a,b,c],m)=>{  // a UV spheroid each, in bands from the top
    const v=[[0,0,c]],f=[],band=[],id=(r,s)=>1+(r-1)*S+s%S,last=1+(R-1)*S;
    for(let r=1;r<R;r++)for(let s=0;s<S;s++){const t=Math.PI*r/R,p=2*Math.PI*s/S;v.push([a*Math.sin(t)*Math.cos(p),b*Math.sin(t)*Math.sin(p),c*Math.cos(t)])}
    v.push([0,0,-c]);
    for(let s=0;s<S;s++){f.push([0,id(1,s),id(1,s+1)]);band.push(0)}
    for(let r=1;r<R-1;r++)for(let s=0;s<S;s++){f.push([id(r,s),id(r+1,s),id(r+1,s+1)],[id(r,s),id(r+1,s+1),id(r,s+1)]);band.push(r,r)}
    for(let s=0;s<S;s++){f.push([last,id(R-1,s+1),id(R-1,s)]);band.push(R-1)}
    const name=dir+"/creature_0"+m,part={head:[],neck:[],torso:[]};
    band.forEach((b,k)=>part[b<2?"head":b<4?"neck":"torso"].push(k+1));
    fs.writeFileSync(name+".off","OFF\n"+v.length+" "+f.length+" 0\n"+v.map(p=>p.map(x=>+x.toFixed(6)).join(" ")).join("\n")+"\n"+f.map(t=>"3 "+t.join(" ")).join("\n")+"\n");
    fs.writeFileSync(name+"_labels.txt",Object.entries(part).map(([l,x])=>l+"\n"+x.join(" ")+"\n").join(""))});
  fs.writeFileSync(dir+"/collection.json",JSON.stringify({version:1,name:"small",meshes:[0,1].map(m=>({mesh:"creature_0"+m+".off",labels:"creature_0"+m+"_labels.txt"}))}))' "$small" ||
  { echo "the small creatures could not be written"; exit 1; }

# The sandbox: the command runs in $box/w/x/y, so paths climbing out of the kit still land in $box.
box="" here=""
new_box() {
  box="$work/cases/$1"
  rm -rf "$box" "$work/inspect_said"
  : > "$work/inspect_said"
  here="$box/w/x/y"
  mkdir -p "$here"
  cp -r "$base" "$here/in"
}
snapshot() {  # regular files by content; folders, links and FIFOs by name (reading a FIFO would block)
  (cd "$box" && find . -type f -print0 | sort -z | xargs -0 -r sha256sum; find . ! -type f | sort | sed 's/^/dir /')
}

# Every command gets at most 4 GiB of address space, so input that makes icomp allocate without bound
# fails its case instead of the machine (not under sanitizers, which reserve terabytes of it).
memory_limit="ulimit -v 4194304"
# Under sanitizers (scripts/test.sh check) icomp runs about 20 times slower: time limits grow 8
# times, and builds skip §4, §7.1, the fold guard, the connectors, the stability estimate and the sibling table (70 s -> 27 s a build), which
# the sanitized suites run on their own; what the catalogue checks there is reading and writing.
slow=1 fast_build=()
if grep -qa -e __asan_init -e __tsan_init -e __msan_init "$icomp"; then
  memory_limit=":" slow=8 fast_build=(--no-contour-optimization --no-c1 --no-connectors --fold-rounds 0 --stability-samples 0 --no-sibling-table)
fi

fail_reason=""
# run "ALLOWED ..." command...: ALLOWED are paths relative to $here the command may write; the exit
# code and words expected are the case's catalogue row ($want, $words).
want="" words=""
run() {
  local allowed=$1
  shift
  [ "${2:-}" != build ] || set -- "$@" "${fast_build[@]}"
  local before after
  before=$(snapshot)
  (cd "$here" && $memory_limit && timeout $((120 * slow)) "$@" >"$work/stdout" 2>"$work/stderr")
  local got=$?
  after=$(snapshot)
  if [ "$got" = 124 ]; then fail_reason="hung (killed after $((120 * slow)) s)"; return 1; fi
  if [ "$got" -gt 128 ]; then fail_reason="crashed (signal $((got - 128))): $(tail -c 300 "$work/stderr")"; return 1; fi
  if [ "$got" != "$want" ]; then fail_reason="exit $got, expected $want: $(head -c 600 "$work/stderr")"; return 1; fi
  if [ "$words" != "-" ]; then
    local w
    IFS=';' read -ra list <<<"$words"
    for w in "${list[@]}"; do
      cat "$work/stdout" "$work/stderr" | grep -qiF -- "$w" || { fail_reason="the message lacks '$w': $(head -c 600 "$work/stderr")"; return 1; }
    done
  fi
  # Every line that differs between the snapshots must lie under an allowed path.
  local line path ok a
  while IFS= read -r line; do
    [ -n "$line" ] || continue
    path=${line#dir }
    [ "$path" != "$line" ] || path=${line#*  }
    path=${path#./}
    ok=0
    for a in $allowed; do
      case "$path" in "w/x/y/$a" | "w/x/y/$a"/*) ok=1 ;; esac
    done
    [ "$ok" = 1 ] || { fail_reason="changed outside what it may write: $path"; return 1; }
  done < <(diff <(echo "$before") <(echo "$after") | sed -n 's/^[<>] //p')
  if find "$work" -name 'ESCAPED*' -print -quit | grep -q .; then
    fail_reason="a file escaped: $(find "$work" -name 'ESCAPED*' | head -3 | tr '\n' ' ')"
    find "$work" -name 'ESCAPED*' -delete  # so the next case is judged on its own
    return 1
  fi
  return 0
}

manifest() {  # folder, then JSON mesh entries: writes folder/collection.json
  local dir=$1; shift
  local entries; entries=$(IFS=,; echo "$*")
  printf '{"version": 1, "name": "hostile", "meshes": [%s]%s}\n' "$entries" "${extra_manifest:-}" > "$dir/collection.json"
}
extra_manifest=""
rename_label() {  # file, old label line, new label line (bytes as printf understands them)
  local file=$1 from=$2 to=$3
  node -e 'const fs=require("fs");const [f,a,b]=process.argv.slice(1);
    const lines=fs.readFileSync(f,"latin1").split("\n");let n=0;
    for(let i=0;i<lines.length;i+=2) if(lines[i]===a){lines[i]=Buffer.from(JSON.parse(b),"utf8").toString("latin1");++n}
    if(!n) throw new Error("no label "+a+" in "+f); fs.writeFileSync(f,lines.join("\n"),"latin1")' "$file" "$from" "$to"
}
kit_files_are_safe() {  # kit folder: every file kit.json names exists inside it, with safe characters only
  node -e 'const fs=require("fs"),path=require("path");const dir=process.argv[1];
    const k=JSON.parse(fs.readFileSync(dir+"/kit.json"));const seen=new Set();
    for(const c of k.components) for(const f of Object.values(c.files)){
      if(!/^[A-Za-z0-9._\/-]+$/.test(f)||f.split("/").some(p=>p===""||p.startsWith("."))) throw new Error("unsafe name "+f);
      if(!fs.existsSync(path.join(dir,f))) throw new Error("missing "+f);
      if(seen.has(f)) throw new Error("two components share "+f); seen.add(f);}
    console.log(k.components.length+" components, "+seen.size+" files")' "$1" >/dev/null
}
count_components() { node -e 'console.log(JSON.parse(require("fs").readFileSync(process.argv[1]+"/kit.json")).components.length)' "$1"; }
kit_meshes() { node -e 'console.log(JSON.parse(require("fs").readFileSync(process.argv[1]+"/kit.json")).meshes.map(m => m.name).join(","))' "$1"; }
use_small_creatures() { rm -r "$here/in" && cp -r "$small" "$here/in"; }
previous_kit_at() {  # a kit of the small creatures icomp wrote before, made outside the checked run: built once a run
  [ -e "$previous_kit/.icomp-kit" ] || (cd "$work" && "$icomp" build small --out previous_kit "${fast_build[@]}" >/dev/null 2>&1) ||
    { fail_reason="the previous kit could not be built"; return 1; }
  cp -r "$previous_kit" "$here/$1"
}

case_label_escapes_labels_file() {
  use_small_creatures
  rename_label "$here/in/creature_00_labels.txt" head '"/../../../../../../ESCAPED"'
  rename_label "$here/in/creature_01_labels.txt" head '"/../../../../../../ESCAPED"'
  run kit "$icomp" build in --out kit && kit_files_are_safe "$here/kit" && [ "$(count_components "$here/kit")" = 6 ] ||
    { [ -n "$fail_reason" ] || fail_reason="kit files unsafe or components lost"; return 1; }
}
case_label_escapes_rename() {
  use_small_creatures
  extra_manifest=', "rename": {"head": "../../../../../../ESCAPED"}'
  manifest "$here/in" '{"mesh": "creature_00.off", "labels": "creature_00_labels.txt"}' '{"mesh": "creature_01.off", "labels": "creature_01_labels.txt"}'
  extra_manifest=""
  run kit "$icomp" build in --out kit && kit_files_are_safe "$here/kit" && [ "$(count_components "$here/kit")" = 6 ] ||
    { [ -n "$fail_reason" ] || fail_reason="kit files unsafe or components lost"; return 1; }
}
case_label_control_character() { rename_label "$here/in/creature_00_labels.txt" head '"he\u001bad"'; run kit "$icomp" build in --out kit; }
case_label_not_utf8() {
  node -e 'const fs=require("fs");const f=process.argv[1];const b=fs.readFileSync(f,"latin1").split("\n");
    for(let i=0;i<b.length;i+=2) if(b[i]==="head") b[i]="he\xffad"; fs.writeFileSync(f,b.join("\n"),"latin1")' "$here/in/creature_00_labels.txt"
  run kit "$icomp" build in --out kit
}
case_label_too_long() {
  rename_label "$here/in/creature_00_labels.txt" head "\"$(head -c 100000 /dev/zero | tr '\0' 'h')\""
  run kit "$icomp" build in --out kit || return 1
  [ "$(wc -c <"$work/stderr")" -lt 4000 ] || { fail_reason="the message echoes the long name ($(wc -c <"$work/stderr") bytes)"; return 1; }
}
case_rename_to_control_character() {
  extra_manifest=', "rename": {"head": "he\nad"}'
  manifest "$here/in" '{"mesh": "creature_00.off", "labels": "creature_00_labels.txt"}' '{"mesh": "creature_01.off", "labels": "creature_01_labels.txt"}'
  extra_manifest=""
  run kit "$icomp" build in --out kit
}
case_same_file_name_two_folders() {
  use_small_creatures
  mkdir -p "$here/in/a" "$here/in/b"
  mv "$here/in/creature_00.off" "$here/in/a/m.off"; mv "$here/in/creature_00_labels.txt" "$here/in/a/m_labels.txt"
  mv "$here/in/creature_01.off" "$here/in/b/m.off"; mv "$here/in/creature_01_labels.txt" "$here/in/b/m_labels.txt"
  manifest "$here/in" '"a/m.off"' '"b/m.off"'
  run kit "$icomp" build in --out kit || return 1
  kit_files_are_safe "$here/kit" && [ "$(count_components "$here/kit")" = 6 ] && [ "$(kit_meshes "$here/kit")" = "a_m,b_m" ] ||
    { fail_reason="expected 6 components of meshes a_m,b_m, got $(count_components "$here/kit") of $(kit_meshes "$here/kit")"; return 1; }
}
case_same_file_listed_twice() {
  use_small_creatures
  manifest "$here/in" '"creature_00.off"' '"creature_00.off"'
  run kit "$icomp" build in --out kit || return 1
  kit_files_are_safe "$here/kit" && [ "$(kit_meshes "$here/kit")" = "creature_00,creature_00-2" ] ||
    { fail_reason="expected meshes creature_00,creature_00-2, got $(kit_meshes "$here/kit")"; return 1; }
}
case_same_stem_two_formats() {
  use_small_creatures
  rm "$here/in/collection.json"
  mv "$here/in/creature_00.off" "$here/in/m.off"; mv "$here/in/creature_00_labels.txt" "$here/in/m_labels.txt"
  creature_obj "$here/in/creature_01.off" "$here/in/creature_01_labels.txt" "$here/in/m.obj"  # the same stem
  rm "$here/in/creature_01.off" "$here/in/creature_01_labels.txt"
  run kit "$icomp" build in --out kit || return 1
  kit_files_are_safe "$here/kit" && [ "$(count_components "$here/kit")" = 6 ] ||
    { fail_reason="expected 6 components with distinct files, got $(count_components "$here/kit") ($(kit_meshes "$here/kit"))"; return 1; }
}
creature_obj() {  # OFF, its label file, OBJ to write with the labels as g groups
  node -e 'const fs=require("fs");const [off,lab,out]=process.argv.slice(1);
    const t=fs.readFileSync(off,"utf8").split(/\s+/).filter(Boolean);let i=1;const nv=+t[i++],nf=+t[i++];i++;
    const v=[];for(let k=0;k<nv;k++){v.push("v "+t[i]+" "+t[i+1]+" "+t[i+2]);i+=3}
    const f=[];for(let k=0;k<nf;k++){f.push([+t[i+1]+1,+t[i+2]+1,+t[i+3]+1]);i+=4}
    const L=fs.readFileSync(lab,"utf8").split("\n");const name=new Array(nf);
    for(let k=0;k+1<L.length;k+=2) for(const x of L[k+1].split(/\s+/).filter(Boolean)) name[+x-1]=L[k];
    const o=[...v];let cur="";for(let k=0;k<nf;k++){if(name[k]!==cur){cur=name[k];o.push("g "+cur)}o.push("f "+f[k].join(" "))}
    fs.writeFileSync(out,o.join("\n")+"\n")' "$1" "$2" "$3"
}
case_label_escapes_obj_group() {  # the mesh file alone: OBJ groups, no label file
  use_small_creatures
  local m
  for m in creature_00 creature_01; do
    creature_obj "$here/in/$m.off" "$here/in/${m}_labels.txt" "$here/in/$m.obj"
    sed -i 's|^g head$|g /../../../../../../ESCAPED|' "$here/in/$m.obj"
    rm "$here/in/$m.off" "$here/in/${m}_labels.txt"
  done
  rm "$here/in/collection.json"
  grep -q "ESCAPED" "$here/in/creature_00.obj" || { fail_reason="no group renamed"; return 1; }
  run kit "$icomp" build in --out kit && kit_files_are_safe "$here/kit" && [ "$(count_components "$here/kit")" = 6 ] ||
    { [ -n "$fail_reason" ] || fail_reason="kit files unsafe or components lost"; return 1; }
}
case_label_nul_byte() { rename_label "$here/in/creature_00_labels.txt" head '"he\u0000ad"'; run kit "$icomp" build in --out kit; }
case_ply_index_huge() {  # the message once converted 1e300 to int64 (undefined behaviour)
  printf 'ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 1e300\n' > "$here/in/m.ply"
  manifest "$here/in" '"m.ply"' '{"mesh": "creature_01.off", "labels": "creature_01_labels.txt"}'
  inspect_and_build
}
case_out_holds_foreign_kit_json() {
  mkdir -p "$here/thesis/src"; echo "chapter 1" > "$here/thesis/thesis.tex"; echo "int main(){}" > "$here/thesis/src/a.c"
  echo '{"mine": true}' > "$here/thesis/kit.json"
  run "" "$icomp" build in --out thesis || return 1
  # Refused before any work: no stage ran.
  ! grep -q "collection" "$work/stderr" || { fail_reason="the build ran before refusing the folder"; return 1; }
}
case_out_holds_user_file() { mkdir -p "$here/kit"; echo keep > "$here/kit/notes.txt"; run "" "$icomp" build in --out kit; }
case_out_is_collection_forced() { run "" "$icomp" build in --out in --force; }
case_out_is_parent_of_collection_forced() { run "" "$icomp" build in --out . --force; }
case_out_is_a_file() { echo keep > "$here/kit"; run "" "$icomp" build in --out kit; }
case_out_is_root() { run "" "$icomp" build in --out /; }
case_out_trailing_slash() {
  use_small_creatures
  run kit "$icomp" build in --out kit/ && run kit "$icomp" build in --out kit/ && kit_files_are_safe "$here/kit" ||
    { [ -n "$fail_reason" ] || fail_reason="kit incomplete"; return 1; }
}
case_out_trailing_dot() { use_small_creatures; run kit "$icomp" build in --out kit/. && kit_files_are_safe "$here/kit"; }
case_out_previous_kit_replaced() {
  use_small_creatures
  previous_kit_at kit && echo stale > "$here/kit/components/stale.stl"
  run kit "$icomp" build in --out kit || return 1
  [ ! -e "$here/kit/components/stale.stl" ] && kit_files_are_safe "$here/kit" || { fail_reason="the previous kit was not replaced whole"; return 1; }
}
case_out_old_kit_without_marker() { use_small_creatures; previous_kit_at kit && rm "$here/kit/.icomp-kit"; run "" "$icomp" build in --out kit; }
case_out_leftover_tmp() {
  use_small_creatures
  previous_kit_at kit && cp -r "$here/kit" "$here/kit.tmp-999999"
  run "kit kit.tmp-999999" "$icomp" build in --out kit || return 1
  [ ! -e "$here/kit.tmp-999999" ] || { fail_reason="the dead build's kit.tmp-999999 is still there"; return 1; }
}
case_out_leftover_old_restored() {
  use_small_creatures
  previous_kit_at kit && mv "$here/kit" "$here/kit.old-999999"
  run "kit kit.old-999999" "$icomp" build in --out kit || return 1
  grep -q "put back" "$work/stderr" && [ ! -e "$here/kit.old-999999" ] && kit_files_are_safe "$here/kit" ||
    { fail_reason="kit.old-999999 not put back: $(head -c 300 "$work/stderr")"; return 1; }
}
case_out_foreign_tmp_name_kept() {
  use_small_creatures
  mkdir -p "$here/kit.tmp-123"; echo keep > "$here/kit.tmp-123/notes.txt"
  run kit "$icomp" build in --out kit
}
case_out_locked() {
  use_small_creatures
  previous_kit_at kit
  flock "$here/.kit.icomp-lock" sleep 20 &
  local holder=$!
  sleep 0.5
  run "" "$icomp" build in --out kit
  local r=$?
  kill "$holder" 2>/dev/null; wait "$holder" 2>/dev/null
  return $r
}
case_mesh_is_folder() { mkdir "$here/in/dir.off"; manifest "$here/in" '"dir.off"' '"creature_01.off"'; run "" "$icomp" inspect in; }
case_mesh_is_fifo() { mkfifo "$here/in/pipe.off"; manifest "$here/in" '"pipe.off"' '"creature_01.off"'; run "" "$icomp" inspect in; }
case_options_is_folder() { mkdir "$here/opts"; run "" "$icomp" build in --out kit --options opts; }
case_options_is_dev_zero() { run "" "$icomp" build in --out kit --options /dev/zero; }
case_kit_json_is_folder() { mkdir -p "$here/kit/kit.json"; run "" "$icomp" assemble kit --random 1 --out c.glb; }
edit_first_component_file() {  # kit folder, new glb path (the stl entry removed)
  node -e 'const fs=require("fs");const f=process.argv[1]+"/kit.json";const k=JSON.parse(fs.readFileSync(f));
    k.components[0].files={glb:process.argv[2]};fs.writeFileSync(f,JSON.stringify(k))' "$1" "$2"
}
case_kit_component_escapes() {
  previous_kit_at kit && edit_first_component_file "$here/kit" "../../../../../etc/passwd"
  run "" "$icomp" assemble kit --random 1 --out c.glb || return 1
  ! grep -q "root:" "$work/stderr" || { fail_reason="the message quotes the outside file"; return 1; }
}
case_kit_component_absolute() {
  previous_kit_at kit && edit_first_component_file "$here/kit" "/etc/passwd"
  run "" "$icomp" assemble kit --random 1 --out c.glb
}
case_assemble_out_is_folder() { previous_kit_at kit && mkdir "$here/c.glb"; run "" "$icomp" assemble kit --random 1 --out c.glb; }
case_assemble_out_exists() { previous_kit_at kit && echo keep > "$here/c.glb"; run "" "$icomp" assemble kit --random 1 --out c.glb; }
case_assemble_force_replaces() {
  previous_kit_at kit && echo old > "$here/c.stl"
  run c.stl "$icomp" assemble kit --random 1 --out c.stl --force || return 1
  [ "$(head -c 3 "$here/c.stl")" != "old" ] || { fail_reason="c.stl not replaced"; return 1; }
}
case_heatmap_trailing_slash() {
  use_small_creatures
  run hm "$icomp" eval in --heatmap hm/ || return 1
  [ "$(ls "$here/hm" | grep -c '\.glb$')" = 2 ] || { fail_reason="expected 2 heat maps in hm/"; return 1; }
}
case_heatmap_foreign_folder() { mkdir -p "$here/hm"; echo keep > "$here/hm/notes.txt"; run "" "$icomp" eval in --heatmap hm; }

# Bad meshes and label files: inspect and build must both give the case's exit code and words (inspect's
# verdict is build's), and a build that fails writes nothing.
inspect_and_build() {
  run "" "$icomp" inspect in || { fail_reason="inspect: $fail_reason"; return 1; }
  cat "$work/stdout" "$work/stderr" > "$work/inspect_said"
  local allowed=""
  [ "$want" = 0 ] && allowed=kit
  run "$allowed" "$icomp" build in --out kit || { fail_reason="build: $fail_reason"; return 1; }
}
edit_off() {  # file, JavaScript changing l (the lines; nv, nf the header's counts)
  node -e 'const fs=require("fs");const f=process.argv[1];const l=fs.readFileSync(f,"utf8").split("\n");
    const [nv,nf]=l[1].split(" ").map(Number);'"$2"';fs.writeFileSync(f,l.join("\n"))' "$1"
}
use_mesh() { sed -i "s|\"creature_00.off\"|\"$1\"|" "$here/in/collection.json"; rm "$here/in/creature_00.off"; }  # file name
# creature_as KIND FILE ARG: creature_00.off written as in/FILE of KIND (stl: the header's count off by ARG; glb: ARG
# bin_past_end or zero_matrix; gltf: ARG uri:<uri>, file:<path> for the buffer, extras_deep or instancing), in its place.
creature_as() {
  node -e 'const fs=require("fs"),path=require("path");const [off,kind,out,arg]=process.argv.slice(1);
    const t=fs.readFileSync(off,"utf8").split(/\s+/).filter(Boolean);let i=1;const nv=+t[i++],nf=+t[i++];i++;
    const V=[],F=[];for(let k=0;k<nv;k++){V.push([+t[i],+t[i+1],+t[i+2]]);i+=3}
    for(let k=0;k<nf;k++){F.push([+t[i+1],+t[i+2],+t[i+3]]);i+=4}
    const f32=(a)=>{const b=Buffer.alloc(4*a.length);a.forEach((x,k)=>b.writeFloatLE(x,4*k));return b};
    const u32=(a)=>{const b=Buffer.alloc(4*a.length);a.forEach((x,k)=>b.writeUInt32LE(x,4*k));return b};
    const pos=f32(V.flat()),idx=u32(F.flat()),data=Buffer.concat([pos,idx]);
    const gltf=(node)=>({asset:{version:"2.0"},scene:0,scenes:[{nodes:[0]}],nodes:[node],
      meshes:[{name:"m",primitives:[{attributes:{POSITION:0},indices:1,extras:{label:"torso"}}]}],
      accessors:[{bufferView:0,componentType:5126,type:"VEC3",count:nv},{bufferView:1,componentType:5125,type:"SCALAR",count:3*nf}],
      bufferViews:[{buffer:0,byteOffset:0,byteLength:pos.length},{buffer:0,byteOffset:pos.length,byteLength:idx.length}],
      buffers:[{byteLength:data.length}]});
    if(kind==="stl"){const b=Buffer.alloc(84+50*nf);b.write("binary STL",0);b.writeUInt32LE(nf+(+arg),80);
      F.forEach((f,k)=>f.forEach((v,c)=>f32(V[v]).copy(b,84+50*k+12+12*c)));fs.writeFileSync(out,b);
    }else if(kind==="glb"){const g=gltf(arg==="zero_matrix"?{mesh:0,matrix:new Array(16).fill(0)}:{mesh:0});
      let js=Buffer.from(JSON.stringify(g));js=Buffer.concat([js,Buffer.alloc((4-js.length%4)%4,32)]);
      const bin=Buffer.concat([data,Buffer.alloc((4-data.length%4)%4)]);
      const body=Buffer.concat([u32([js.length,0x4E4F534A]),js,u32([bin.length+(arg==="bin_past_end"?1<<20:0),0x004E4942]),bin]);
      fs.writeFileSync(out,Buffer.concat([Buffer.from("glTF"),u32([2,12+body.length]),body]));
    }else{const g=gltf({mesh:0});
      if(arg.startsWith("uri:"))g.buffers[0].uri=arg.slice(4);
      else if(arg.startsWith("file:")){const f=path.join(path.dirname(out),arg.slice(5));fs.mkdirSync(path.dirname(f),{recursive:true});
        fs.writeFileSync(f,data);g.buffers[0].uri=arg.slice(5)}
      else g.buffers[0].uri="data:application/octet-stream;base64,"+data.toString("base64");
      if(arg==="instancing"){g.nodes=[];for(let k=0;k<60;k++)g.nodes.push({children:[k+1,k+1]});g.nodes.push({mesh:0})}
      let text=JSON.stringify(g);
      if(arg==="extras_deep")text=text.replace("\"extras\":{","\"extras\":{\"deep\":"+"[".repeat(20000)+"]".repeat(20000)+",");
      fs.writeFileSync(out,text)}' "$here/in/creature_00.off" "$1" "$here/in/$2" "${3:-}"
  use_mesh "$2"
}
scale_coordinates() { for m in creature_00 creature_01; do edit_off "$here/in/$m.off" "for(let k=2;k<2+nv;k++)l[k]=l[k].split(\" \").map(x=>+x*$1).join(\" \")"; done; }
set_manifest() {  # JavaScript changing j, the manifest
  node -e 'const fs=require("fs");const f=process.argv[1];const j=JSON.parse(fs.readFileSync(f));'"$1"';fs.writeFileSync(f,JSON.stringify(j))' "$here/in/collection.json"
}
message_has_no() {  # text [grep option, e.g. -w]: fails when what inspect or build said holds it
  ! cat "$work/inspect_said" "$work/stdout" "$work/stderr" | grep -qF ${2:-} -- "$1" ||
    { fail_reason="the message shows '$1': $(head -c 300 "$work/stderr")"; return 1; }
}

case_off_vertex_count_huge() { printf 'OFF\n1000000000000 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n' > "$here/in/creature_00.off"; inspect_and_build; }
case_off_truncated() { head -c 200000 "$here/in/creature_00.off" > "$here/cut" && mv "$here/cut" "$here/in/creature_00.off"; inspect_and_build; }
case_off_nan_coordinate() { edit_off "$here/in/creature_00.off" 'l[2]="nan 0 0"'; inspect_and_build; }
case_off_inf_coordinate() { edit_off "$here/in/creature_00.off" 'l[2]="0 inf 0"'; inspect_and_build; }
case_off_face_index_out_of_range() { edit_off "$here/in/creature_00.off" 'l[2+nv]="3 0 1 "+nv'; inspect_and_build; }
case_obj_face_index_out_of_range() {
  printf 'v 0 0 0\nv 1 0 0\nv 0 1 0\ng torso\nf 1 2 4\n' > "$here/in/m.obj"
  manifest "$here/in" '"m.obj"' '{"mesh": "creature_01.off", "labels": "creature_01_labels.txt"}'
  inspect_and_build
}
case_mesh_empty_file() { : > "$here/in/creature_00.off"; inspect_and_build; }
case_ply_list_length_huge() {
  { printf 'ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n'
    printf 'element face 1\nproperty list uint int vertex_indices\nend_header\n'
    node -e 'const b=Buffer.alloc(52);[0,0,0,1,0,0,0,1,0].forEach((x,k)=>b.writeFloatLE(x,4*k));b.writeUInt32LE(4294967295,36);
      [0,1,2].forEach((x,k)=>b.writeInt32LE(x,40+4*k));process.stdout.write(b)'; } > "$here/in/creature_00.ply"
  use_mesh creature_00.ply
  inspect_and_build
}
case_stl_count_larger() { creature_as stl creature_00.stl 100; inspect_and_build; }
case_stl_count_smaller() { creature_as stl creature_00.stl -100; inspect_and_build; }
case_glb_chunk_past_end() { creature_as glb creature_00.glb bin_past_end; inspect_and_build; }
case_labels_face_out_of_range() { printf 'head\n99999\n' >> "$here/in/creature_00_labels.txt"; inspect_and_build; }
case_seg_too_few_lines() {
  node -e 'const fs=require("fs");const [lab,seg]=process.argv.slice(1);const L=fs.readFileSync(lab,"utf8").split("\n");const v=[];
    for(let k=0;k+1<L.length;k+=2) for(const x of L[k+1].split(" ").filter(Boolean)) v[+x-1]=k/2;
    fs.writeFileSync(seg,v.slice(0,v.length-10).join("\n")+"\n")' "$here/in/creature_00_labels.txt" "$here/in/creature_00.seg"
  rm "$here/in/creature_00_labels.txt" "$here/in/collection.json"
  inspect_and_build
}
case_labels_no_common_label() { sed -i 's/^[a-z]*$/other_&/' "$here/in/creature_00_labels.txt"; inspect_and_build; }
plain_folder_skips() {  # the name of the file that is no mesh: inspect lists the two creatures only, build makes their kit
  run "" "$icomp" inspect in || { fail_reason="inspect: $fail_reason"; return 1; }
  grep -q "^collection in: 2 meshes" "$work/stdout" && ! grep -qF "$1" "$work/stdout" ||
    { fail_reason="inspect: $(head -1 "$work/stdout")"; return 1; }
  run kit "$icomp" build in --out kit || { fail_reason="build: $fail_reason"; return 1; }
  [ "$(kit_meshes "$here/kit")" = "creature_00,creature_01" ] || { fail_reason="kit meshes: $(kit_meshes "$here/kit")"; return 1; }
}
case_plain_folder_fifo() { use_small_creatures; rm "$here/in/collection.json"; mkfifo "$here/in/pipe.off"; plain_folder_skips pipe.off; }
case_plain_folder_dev_zero() { use_small_creatures; rm "$here/in/collection.json"; ln -s /dev/zero "$here/in/zero.off"; plain_folder_skips zero.off; }
case_gltf_buffer_uri_escapes() {
  creature_as gltf creature_00.gltf "uri:$(printf '../%.0s' {1..40})etc/passwd"
  inspect_and_build && message_has_no "root:" && message_has_no "$(stat -c %s /etc/passwd)" -w
}
case_gltf_buffer_uri_absolute() {
  creature_as gltf creature_00.gltf uri:/etc/passwd
  inspect_and_build && message_has_no "root:" && message_has_no "$(stat -c %s /etc/passwd)" -w
}
case_gltf_buffer_link_escapes() {
  creature_as gltf creature_00.gltf file:creature_00.bin
  ln -sf /etc/passwd "$here/in/creature_00.bin"
  inspect_and_build && message_has_no "root:" && message_has_no "$(stat -c %s /etc/passwd)" -w
}
case_gltf_buffer_file_inside() {
  use_small_creatures
  creature_as gltf creature_00.gltf file:buffers/creature_00.bin
  inspect_and_build && [ "$(count_components "$here/kit")" = 6 ] || { [ -n "$fail_reason" ] || fail_reason="expected 6 components"; return 1; }
}
case_gltf_buffer_outside_allowed() {
  use_small_creatures
  creature_as gltf creature_00.gltf file:../../outside/creature_00.bin
  [ -f "$box/w/x/outside/creature_00.bin" ] || { fail_reason="the buffer is not outside the collection"; return 1; }
  run kit "$icomp" build in --out kit --allow-outside && [ "$(count_components "$here/kit")" = 6 ] ||
    { [ -n "$fail_reason" ] || fail_reason="expected 6 components"; return 1; }
}
case_gltf_extras_nested_deep() { creature_as gltf creature_00.gltf extras_deep; inspect_and_build; }
case_gltf_exponential_instancing() { creature_as gltf creature_00.gltf instancing; inspect_and_build; }
case_glb_node_matrix_zero() { creature_as glb creature_00.glb zero_matrix; inspect_and_build; }
case_off_all_vertices_one_point() { edit_off "$here/in/creature_00.off" 'for(let k=2;k<2+nv;k++)l[k]="0.5 0.5 0.5"'; inspect_and_build; }
case_coordinates_huge() { scale_coordinates 1e200; inspect_and_build; }
case_coordinates_tiny() { scale_coordinates 1e-200; inspect_and_build; }
case_transform_huge() { set_manifest 'j.meshes[0].transform=[[1e200,0,0,0],[0,1e200,0,0],[0,0,1e200,0],[0,0,0,1]]'; inspect_and_build; }
case_manifest_common_size_huge() { set_manifest 'j.options={common_size:1e300}'; inspect_and_build; }
case_manifest_common_size_tiny() { set_manifest 'j.options={common_size:1e-300}'; inspect_and_build; }
case_options_connector_size_zero() {
  echo '{"connector": {"size": 0}}' > "$here/o.json"
  run "" "$icomp" build in --out kit --options o.json || return 1
  local from_json; from_json=$(grep -o "connector.size.*" "$work/stderr")
  want=2 words="connector.size (--connector-size) must be a number from 0.001 to 10000;got 0"
  run "" "$icomp" build in --out kit --connector-size 0 || { fail_reason="the flag: $fail_reason"; return 1; }
  [ "$(grep -o "connector.size.*" "$work/stderr" | head -1)" = "$from_json" ] ||
    { fail_reason="the flag says '$(grep -o "connector.size.*" "$work/stderr" | head -1)', --options '$from_json'"; return 1; }
}
case_options_weights_unknown_mesh() {
  echo '{"weights": {"nosuch": [1, 1, 1]}}' > "$here/o.json"
  run "" "$icomp" build in --out kit --options o.json
}
case_options_weights_wrong_count() {
  echo '{"weights": {"creature_00": [1, 1, 1]}}' > "$here/o.json"
  run "" "$icomp" build in --out kit --options o.json
}
soup_off() {  # OFF file, its label file, N: N separate triangles on a grid, the first half torso, the rest head
  node -e 'const fs=require("fs");const [off,lab,count]=process.argv.slice(1);const n=+count,w=Math.ceil(Math.sqrt(n)),v=[],f=[];
    for(let k=0;k<n;k++){const x=2*(k%w),y=2*Math.floor(k/w);v.push(x+" "+y+" 0",(x+1)+" "+y+" 0",x+" "+(y+1)+" 0");f.push("3 "+3*k+" "+(3*k+1)+" "+(3*k+2))}
    fs.writeFileSync(off,"OFF\n"+3*n+" "+n+" 0\n"+v.join("\n")+"\n"+f.join("\n")+"\n");
    const ids=(a,b)=>Array.from({length:b-a},(_,k)=>a+k+1).join(" ");
    fs.writeFileSync(lab,"torso\n"+ids(0,n/2)+"\nhead\n"+ids(n/2,n)+"\n")' "$1" "$2" "$3"
}
outside_manifest() {  # the first creature's mesh moved out of the collection, the manifest naming it by ../
  mkdir -p "$box/w/x/outside"; mv "$here/in/creature_00.off" "$box/w/x/outside/m.off"
  sed -i 's|"creature_00.off"|"../../outside/m.off"|' "$here/in/collection.json"
}
case_manifest_mesh_outside() { outside_manifest; inspect_and_build; }
case_manifest_mesh_absolute() {
  sed -i 's|"creature_00.off"|"/etc/passwd"|' "$here/in/collection.json"
  inspect_and_build || return 1
  ! grep -q "root:" "$work/stderr" "$work/inspect_said" || { fail_reason="the message quotes /etc/passwd"; return 1; }
}
case_manifest_labels_link_outside() {
  mkdir -p "$box/w/outside"; mv "$here/in/creature_00_labels.txt" "$box/w/outside/l.txt"
  ln -s "$box/w/outside/l.txt" "$here/in/link_labels.txt"
  sed -i 's|"creature_00_labels.txt"|"link_labels.txt"|' "$here/in/collection.json"
  grep -q link_labels "$here/in/collection.json" || { fail_reason="the manifest names no labels file"; return 1; }
  inspect_and_build
}
case_manifest_outside_allowed() {
  use_small_creatures
  outside_manifest
  run kit "$icomp" build in --out kit --allow-outside && [ "$(count_components "$here/kit")" = 6 ] ||
    { [ -n "$fail_reason" ] || fail_reason="expected 6 components, got $(count_components "$here/kit")"; return 1; }
}
case_input_over_size_limit() {
  rm "$here/in/collection.json"
  soup_off "$here/in/soup.off" "$here/in/soup_labels.txt" 30000
  run "" "$icomp" inspect in --max-input-mb 1
}
case_max_input_mb_zero() { run "" "$icomp" inspect in --max-input-mb 0; }
case_manifest_up_overflows() {
  extra_manifest=', "up": [1e200, 1e200, 1e200]'
  manifest "$here/in" '{"mesh": "creature_00.off", "labels": "creature_00_labels.txt"}' '{"mesh": "creature_01.off", "labels": "creature_01_labels.txt"}'
  extra_manifest=""
  inspect_and_build
}
case_off_65536_separate_triangles() {
  use_small_creatures
  soup_off "$here/in/creature_00.off" "$here/in/creature_00_labels.txt" 65536
  local start=$SECONDS
  inspect_and_build || return 1
  ((SECONDS - start <= 30 * slow)) || { fail_reason="inspect and build took $((SECONDS - start)) s"; return 1; }
  grep -q "creature_00.off is left out of the kit: it gives no slot" "$work/stderr" && [ "$(count_components "$here/kit")" = 3 ] ||
    { fail_reason="expected the soup left out and 3 components: $(grep -i "left out" "$work/stderr" | head -3)"; return 1; }
}
case_labels_fragmented_every_mesh() {
  rm -r "$here/in"; mkdir "$here/in"
  soup_off "$here/in/s1.off" "$here/in/s1_labels.txt" 16000
  soup_off "$here/in/s2.off" "$here/in/s2_labels.txt" 16000
  local start=$SECONDS
  inspect_and_build || return 1
  ((SECONDS - start <= 20 * slow)) || { fail_reason="inspect and build took $((SECONDS - start)) s"; return 1; }
}
case_off_million_separate_triangles() {  # inspect only: a build would read the 57 MB again to leave it out again
  rm "$here/in/collection.json"
  soup_off "$here/in/soup.off" "$here/in/soup_labels.txt" $((1000000 / slow))
  local start=$SECONDS
  run "" "$icomp" inspect in || return 1
  ((SECONDS - start <= 60 * slow)) || { fail_reason="inspect took $((SECONDS - start)) s"; return 1; }
}
# The tetrahedron of case_off_extra_disconnected_piece added to mesh $1.
add_floating_tetrahedron() {
  local nf; nf=$(sed -n 2p "$here/in/$1.off" | cut -d' ' -f2)
  edit_off "$here/in/$1.off" 'const V=l.slice(2,2+nv),F=l.slice(2+nv,2+nv+nf);V.push("5 5 5","6 5 5","5 6 5","5 5 6");
    for(const [a,b,c] of [[0,2,1],[0,1,3],[0,3,2],[1,2,3]])F.push("3 "+(nv+a)+" "+(nv+b)+" "+(nv+c));
    l.length=0;l.push("OFF",(nv+4)+" "+(nf+4)+" 0",...V,...F,"")'
  node -e 'const fs=require("fs");const f=process.argv[1];const L=fs.readFileSync(f,"utf8").split("\n");const i=L.indexOf("torso");
    const nf=+process.argv[2];L[i+1]+=" "+[1,2,3,4].map(k=>nf+k).join(" ");fs.writeFileSync(f,L.join("\n"))' "$here/in/$1_labels.txt" "$nf"
}
case_off_two_meshes_disconnected_pieces() {
  use_small_creatures
  # Three clean copies keep one torso patch the usual count.
  for k in 2 3 4; do
    cp "$here/in/creature_0$((k % 2)).off" "$here/in/creature_0$k.off"; cp "$here/in/creature_0$((k % 2))_labels.txt" "$here/in/creature_0${k}_labels.txt"
  done
  rm "$here/in/collection.json"
  add_floating_tetrahedron creature_00
  add_floating_tetrahedron creature_01
  inspect_and_build || return 1
  grep -q "creature_00.off is left out of the kit" "$work/stderr" && grep -q "creature_01.off is left out of the kit" "$work/stderr" &&
    [ "$(count_components "$here/kit")" = 9 ] ||
    { fail_reason="expected creature_00 and creature_01 left out and 9 components, got $(count_components "$here/kit")"; return 1; }
  # The stages ran twice: once failing on both meshes, once without them (progress starts each run at "contours").
  local runs; runs=$(grep -c "contours 0%" "$work/stderr")
  [ "$runs" = 2 ] || { fail_reason="the stages ran $runs times, not 2"; return 1; }
}
case_off_extra_disconnected_piece() {
  use_small_creatures
  cp "$here/in/creature_01.off" "$here/in/creature_02.off"; cp "$here/in/creature_01_labels.txt" "$here/in/creature_02_labels.txt"
  rm "$here/in/collection.json"
  add_floating_tetrahedron creature_00
  inspect_and_build || return 1
  grep -q "creature_00.off is left out of the kit" "$work/stderr" && [ "$(count_components "$here/kit")" = 6 ] ||
    { fail_reason="expected creature_00 left out and 6 components, got $(count_components "$here/kit")"; return 1; }
}

selected=("$@")
passed=0 failed=0 row_index=-1
for row in "${catalogue[@]}"; do
  IFS='|' read -r name what code words <<<"$row"
  row_index=$((row_index + 1))
  ((row_index % shards == shard)) || continue
  if ((${#selected[@]})) && [[ ! " ${selected[*]} " == *" $name "* ]]; then continue; fi
  new_box "$name"
  fail_reason="" want=$code case_start=$SECONDS
  grep -qF -- "case_$name()" "$0" || { echo "FAIL $name: no case_$name"; failed=$((failed + 1)); continue; }
  if "case_$name"; then
    passed=$((passed + 1)); echo "ok   $name ($((SECONDS - case_start)) s)"
    rm -rf "$box"
  else
    failed=$((failed + 1)); echo "FAIL $name: ${fail_reason:-a check failed}"
  fi
done
echo "hostile_input: $passed passed, $failed failed"
[ "$failed" = 0 ]
