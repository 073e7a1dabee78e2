mkdir -p run
for i in 0 1 2; do cp sample_dumps/star_00000 run/star_0000$i; done
cp sample_dumps/star.in run/
phantom-eos recompute run/ -o eos/ -j 2          # every dump of run/; outputs and the run summary in eos/
phantom-eos recompute run/ -o eos/ -j 2          # a rerun skips the outputs that are up to date
