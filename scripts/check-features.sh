#!/usr/bin/env bash
# Issue 12: each library crate builds and its unit tests pass with and without its optional
# features (obs: `serde`, off by default; stochastic: `serde`, on by default; smooth and pvt
# have none). Cheap by design: `cargo check`, and the unit tests (`--lib`) of the two crates
# with features, in the dev profile.
set -euo pipefail
cd "$(dirname "$0")/.."
run() { echo "+ $*" >&2; "$@"; }
for crate in obs stochastic; do
    run cargo check -p "$crate" --no-default-features --all-targets
    run cargo check -p "$crate" --all-features --all-targets
    run cargo test -p "$crate" --no-default-features --lib -q
done
run cargo test -p obs --features serde --lib -q
# smooth and pvt take stochastic without its default features: nothing here may need serde.
run cargo check -p gnss-constants -p smooth -p pvt -p sim -p rtcm --all-targets
# The library crates pack and their packages build on their own (issue 12). Together:
# smooth, pvt, sim and rtcm need their path dependencies, unpublished, in the same run.
# The packages are verified in a target directory of their own, made afresh: cargo builds the
# packed path dependencies as registry crates, whose build it never redoes, so a kept target
# directory would build smooth against an older stochastic.
target_dir="$(cargo metadata --format-version 1 --no-deps | sed -n 's/.*"target_directory":"\([^"]*\)".*/\1/p')"
verify_dir="${target_dir:-target}/package-verify"
rm -rf "$verify_dir" "${target_dir:-target}/package"
# Cargo also extracts the packed crates of its temporary registry into
# $CARGO_HOME/registry/src/-HASH/, the hash of the registry's path, and never re-extracts one it
# finds there: a clone at the same path as an earlier run verified smooth against that run's
# stochastic. Those extractions (only cargo package makes `-HASH` folders) go first.
rm -rf "${CARGO_HOME:-$HOME/.cargo}"/registry/src/-*/{gnss-constants,obs,stochastic,smooth,pvt,sim,rtcm}-[0-9]*
CARGO_TARGET_DIR="$verify_dir" \
run cargo package -p gnss-constants -p obs -p stochastic -p smooth -p pvt -p sim -p rtcm --allow-dirty -q
# No public item without docs and no broken intra-doc link (issue 12).
RUSTDOCFLAGS="-D warnings" run cargo doc --workspace --no-deps -q
echo "check-features: ok" >&2
