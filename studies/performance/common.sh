# Shared by the benchmark scripts (sourced): lattice dimensions of each size, and the settled bed of a dense size.
# dims SIZE -> "nx ny nz" (1e3 1e4 1e5 1e6 and dense1e4 dense1e5)
dims() { case $1 in 1e3) echo "10 10 10";; 1e4|dense1e4) echo "20 20 25";; 1e5|dense1e5) echo "50 50 40";; 1e6) echo "100 100 100";; esac; }
# dense_bed SIZE SHARED TMP -> path of ../shared/data/dense_N.csv (unpacked into TMP if only the .gz exists); empty
# (and a message on stderr) if there is none
dense_bed() {
  local src="$2/data/dense_${1#dense}.csv"
  [ -f "$src" ] || { [ -f "$src.gz" ] && gunzip -c "$src.gz" > "$3/dense.csv" && src="$3/dense.csv"; }
  if [ -f "$src" ]; then echo "$src"; else echo "no dense bed for $1 in $2/data" >&2; fi
}
