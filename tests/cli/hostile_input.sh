#!/usr/bin/env bash
# The catalogue of bad input (issue #38): each case makes its input at test time in a sandbox of
# its own, runs one icomp command there and checks
#   - the exit code (0, 1 or 2: never a crash, never a hang — every command runs under a timeout),
#   - the words its message must contain (stderr, or stdout for inspect's report; case-insensitive),
#   - that nothing in the sandbox changed except under the paths the case allows the command to
#     write (its --out): no file of the "user's" removed or altered, nothing written elsewhere, no
#     debris (lock files, .tmp-/.old- folders) left behind,
#   - that no file named ESCAPED* appeared anywhere under the work folder.
# Usage: hostile_input.sh <icomp> <work dir> <source dir> [case ...]   (no case: all)
#        hostile_input.sh --table     the catalogue as the markdown table docs/reliability.md holds
set -uo pipefail

# name | what the input is | exit | words the message holds ("-": none)
catalogue=(
  "label_escapes_labels_file|a label \`/../../../../../../ESCAPED\` in a _labels.txt|0|-"
  "label_escapes_rename|a manifest rename to \`../../../../../../ESCAPED\`|0|-"
  "label_control_character|a label name holding an escape character (\\\\x1b)|1|control character;creature_00_labels.txt:"
  "label_not_utf8|a label name with bytes that are not UTF-8|1|not UTF-8;creature_00_labels.txt:"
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
mkdir -p "$work"
base="$work/base"
if [ ! -s "$base/collection.json" ]; then
  rm -rf "$base"
  "$icomp" example "$base" --count 2 >/dev/null || { echo "icomp example failed"; exit 1; }
fi

# The sandbox: the command runs in $box/w/x/y, so paths climbing out of the kit still land in $box.
box="" here=""
new_box() {
  box="$work/cases/$1"
  rm -rf "$box"
  here="$box/w/x/y"
  mkdir -p "$here"
  cp -r "$base" "$here/in"
}
snapshot() {  # regular files by content; folders, links and FIFOs by name (reading a FIFO would block)
  (cd "$box" && find . -type f -print0 | sort -z | xargs -0 -r sha256sum; find . ! -type f | sort | sed 's/^/dir /')
}

fail_reason=""
# run "ALLOWED ..." command...: ALLOWED are paths relative to $here the command may write; the exit
# code and words expected are the case's catalogue row ($want, $words).
want="" words=""
run() {
  local allowed=$1
  shift
  local before after
  before=$(snapshot)
  (cd "$here" && timeout 120 "$@" >"$work/stdout" 2>"$work/stderr")
  local got=$?
  after=$(snapshot)
  if [ "$got" = 124 ]; then fail_reason="hung (killed after 120 s)"; return 1; fi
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
build_kit_at() { (cd "$here" && "$icomp" build in --out "$1" >/dev/null 2>&1); }  # a previous kit, made outside the checked run

case_label_escapes_labels_file() {
  rename_label "$here/in/creature_00_labels.txt" head '"/../../../../../../ESCAPED"'
  rename_label "$here/in/creature_01_labels.txt" head '"/../../../../../../ESCAPED"'
  run kit "$icomp" build in --out kit && kit_files_are_safe "$here/kit" && [ "$(count_components "$here/kit")" = 20 ] ||
    { [ -n "$fail_reason" ] || fail_reason="kit files unsafe or components lost"; return 1; }
}
case_label_escapes_rename() {
  extra_manifest=', "rename": {"head": "../../../../../../ESCAPED"}'
  manifest "$here/in" '{"mesh": "creature_00.off", "labels": "creature_00_labels.txt"}' '{"mesh": "creature_01.off", "labels": "creature_01_labels.txt"}'
  extra_manifest=""
  run kit "$icomp" build in --out kit && kit_files_are_safe "$here/kit" && [ "$(count_components "$here/kit")" = 20 ] ||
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
  mkdir -p "$here/in/a" "$here/in/b"
  mv "$here/in/creature_00.off" "$here/in/a/m.off"; mv "$here/in/creature_00_labels.txt" "$here/in/a/m_labels.txt"
  mv "$here/in/creature_01.off" "$here/in/b/m.off"; mv "$here/in/creature_01_labels.txt" "$here/in/b/m_labels.txt"
  manifest "$here/in" '"a/m.off"' '"b/m.off"'
  run kit "$icomp" build in --out kit || return 1
  kit_files_are_safe "$here/kit" && [ "$(count_components "$here/kit")" = 20 ] && [ "$(kit_meshes "$here/kit")" = "a_m,b_m" ] ||
    { fail_reason="expected 20 components of meshes a_m,b_m, got $(count_components "$here/kit") of $(kit_meshes "$here/kit")"; return 1; }
}
case_same_file_listed_twice() {
  manifest "$here/in" '"creature_00.off"' '"creature_00.off"'
  run kit "$icomp" build in --out kit || return 1
  kit_files_are_safe "$here/kit" && [ "$(kit_meshes "$here/kit")" = "creature_00,creature_00-2" ] ||
    { fail_reason="expected meshes creature_00,creature_00-2, got $(kit_meshes "$here/kit")"; return 1; }
}
case_same_stem_two_formats() {
  rm "$here/in/collection.json"
  mv "$here/in/creature_00.off" "$here/in/m.off"; mv "$here/in/creature_00_labels.txt" "$here/in/m_labels.txt"
  # The second creature as an OBJ of the same stem, its labels as g groups.
  node -e 'const fs=require("fs");const [off,lab,out]=process.argv.slice(1);
    const t=fs.readFileSync(off,"utf8").split(/\s+/).filter(Boolean);let i=1;const nv=+t[i++],nf=+t[i++];i++;
    const v=[];for(let k=0;k<nv;k++){v.push("v "+t[i]+" "+t[i+1]+" "+t[i+2]);i+=3}
    const f=[];for(let k=0;k<nf;k++){f.push([+t[i+1]+1,+t[i+2]+1,+t[i+3]+1]);i+=4}
    const L=fs.readFileSync(lab,"utf8").split("\n");const name=new Array(nf);
    for(let k=0;k+1<L.length;k+=2) for(const x of L[k+1].split(/\s+/).filter(Boolean)) name[+x-1]=L[k];
    const o=[...v];let cur="";for(let k=0;k<nf;k++){if(name[k]!==cur){cur=name[k];o.push("g "+cur)}o.push("f "+f[k].join(" "))}
    fs.writeFileSync(out,o.join("\n")+"\n")' "$here/in/creature_01.off" "$here/in/creature_01_labels.txt" "$here/in/m.obj"
  rm "$here/in/creature_01.off" "$here/in/creature_01_labels.txt"
  run kit "$icomp" build in --out kit || return 1
  kit_files_are_safe "$here/kit" && [ "$(count_components "$here/kit")" = 20 ] ||
    { fail_reason="expected 20 components with distinct files, got $(count_components "$here/kit") ($(kit_meshes "$here/kit"))"; return 1; }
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
  run kit "$icomp" build in --out kit/ && run kit "$icomp" build in --out kit/ && kit_files_are_safe "$here/kit" ||
    { [ -n "$fail_reason" ] || fail_reason="kit incomplete"; return 1; }
}
case_out_trailing_dot() { run kit "$icomp" build in --out kit/. && kit_files_are_safe "$here/kit"; }
case_out_previous_kit_replaced() {
  build_kit_at kit && echo stale > "$here/kit/components/stale.stl"
  run kit "$icomp" build in --out kit || return 1
  [ ! -e "$here/kit/components/stale.stl" ] && kit_files_are_safe "$here/kit" || { fail_reason="the previous kit was not replaced whole"; return 1; }
}
case_out_old_kit_without_marker() { build_kit_at kit && rm "$here/kit/.icomp-kit"; run "" "$icomp" build in --out kit; }
case_out_leftover_tmp() {
  build_kit_at kit && cp -r "$here/kit" "$here/kit.tmp-999999"
  run "kit kit.tmp-999999" "$icomp" build in --out kit || return 1
  [ ! -e "$here/kit.tmp-999999" ] || { fail_reason="the dead build's kit.tmp-999999 is still there"; return 1; }
}
case_out_leftover_old_restored() {
  build_kit_at kit && mv "$here/kit" "$here/kit.old-999999"
  run "kit kit.old-999999" "$icomp" build in --out kit || return 1
  grep -q "put back" "$work/stderr" && [ ! -e "$here/kit.old-999999" ] && kit_files_are_safe "$here/kit" ||
    { fail_reason="kit.old-999999 not put back: $(head -c 300 "$work/stderr")"; return 1; }
}
case_out_foreign_tmp_name_kept() {
  mkdir -p "$here/kit.tmp-123"; echo keep > "$here/kit.tmp-123/notes.txt"
  run kit "$icomp" build in --out kit
}
case_out_locked() {
  build_kit_at kit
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
  build_kit_at kit && edit_first_component_file "$here/kit" "../../../../../etc/passwd"
  run "" "$icomp" assemble kit --random 1 --out c.glb || return 1
  ! grep -q "root:" "$work/stderr" || { fail_reason="the message quotes the outside file"; return 1; }
}
case_kit_component_absolute() {
  build_kit_at kit && edit_first_component_file "$here/kit" "/etc/passwd"
  run "" "$icomp" assemble kit --random 1 --out c.glb
}
case_assemble_out_is_folder() { build_kit_at kit && mkdir "$here/c.glb"; run "" "$icomp" assemble kit --random 1 --out c.glb; }
case_assemble_out_exists() { build_kit_at kit && echo keep > "$here/c.glb"; run "" "$icomp" assemble kit --random 1 --out c.glb; }
case_assemble_force_replaces() {
  build_kit_at kit && echo old > "$here/c.stl"
  run c.stl "$icomp" assemble kit --random 1 --out c.stl --force || return 1
  [ "$(head -c 3 "$here/c.stl")" != "old" ] || { fail_reason="c.stl not replaced"; return 1; }
}
case_heatmap_trailing_slash() {
  run hm "$icomp" eval in --heatmap hm/ || return 1
  [ "$(ls "$here/hm" | grep -c '\.glb$')" = 2 ] || { fail_reason="expected 2 heat maps in hm/"; return 1; }
}
case_heatmap_foreign_folder() { mkdir -p "$here/hm"; echo keep > "$here/hm/notes.txt"; run "" "$icomp" eval in --heatmap hm; }

selected=("$@")
passed=0 failed=0
for row in "${catalogue[@]}"; do
  IFS='|' read -r name what code words <<<"$row"
  if ((${#selected[@]})) && [[ ! " ${selected[*]} " == *" $name "* ]]; then continue; fi
  new_box "$name"
  fail_reason="" want=$code
  grep -qF -- "case_$name()" "$0" || { echo "FAIL $name: no case_$name"; failed=$((failed + 1)); continue; }
  if "case_$name"; then
    passed=$((passed + 1)); echo "ok   $name"
    rm -rf "$box"
  else
    failed=$((failed + 1)); echo "FAIL $name: ${fail_reason:-a check failed}"
  fi
done
echo "hostile_input: $passed passed, $failed failed"
[ "$failed" = 0 ]
