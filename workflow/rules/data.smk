# Data stages: synth (generated inputs), convert (-> volume store), stats (pooled per run).


# One generator job per synthetic timestep (each step is generated independently).
if rf.synth_runs(CFG):

    rule synth:
        output:
            f"{DATA}/{{run}}/input/pv_insitu_{{res}}x{{res}}x{{res}}_{{tid}}.vti",
        wildcard_constraints:
            run="|".join(rf.synth_runs(CFG)),
            res=r"\d+",
        params:
            model=lambda w: CFG["runs"][w.run]["synth"]["model"],
            seed=lambda w: CFG["runs"][w.run]["synth"]["seed"],
            fields=lambda w: rf.synth_fields(CFG, w.run),
            outdir=lambda w, output: os.path.dirname(output[0]),
        log:
            f"{LOGS}/synth/{{run}}_{{res}}_{{tid}}.log",
        resources:
            mem_mb=lambda w: plan.mem_mb_convert(CFG, w.run),
        shell:
            "python -m volpipe.cli workflow synth --model {params.model} "
            "--resolution {wildcards.res} --timestep {wildcards.tid} --seed {params.seed} "
            "--fields {params.fields} --out {params.outdir} > {log} 2>&1"


# Input timestep file -> store entry; timestep.json is written last, so it marks a whole entry.
rule convert:
    input:
        lambda w: plan.input_path(CFG, w.run, int(w.tid)),
    output:
        f"{DATA}/{{run}}/store/{VARIANT}/{{tid}}/timestep.json",
    params:
        entry=lambda w, output: os.path.dirname(output[0]),
        fields=lambda w: ",".join(plan.fields_for_run(CFG, w.run)),
        options=rf.convert_options(CFG),
    log:
        f"{LOGS}/convert/{{run}}_{{tid}}.log",
    resources:
        mem_mb=lambda w: plan.mem_mb_convert(CFG, w.run),
    shell:
        "python -m volpipe.cli convert {input:q} --out {params.entry} --fields {params.fields} "
        "{params.options} --run {wildcards.run} --timestep {wildcards.tid} > {log} 2>&1"


rule stats:
    input:
        rf.stats_entries(CFG),
    output:
        f"{DATA}/{{run}}/store/{VARIANT}/stats.json",
    params:
        entries=lambda w, input: " ".join(os.path.dirname(p) for p in input),
        fields=lambda w: ",".join(plan.fields_for_run(CFG, w.run)),
        percentiles=",".join(f"{p:g}" for p in plan.stats_percentiles(CFG)),
        bins=CFG["stats"]["bins"],
    log:
        f"{LOGS}/stats/{{run}}.log",
    resources:
        mem_mb=lambda w: plan.mem_mb_convert(CFG, w.run),
    shell:
        "python -m volpipe.cli stats {params.entries} --out {output:q} --fields {params.fields} "
        "--percentiles {params.percentiles} --bins {params.bins} --run {wildcards.run} "
        "> {log} 2>&1"


# Gradient statistics (|grad f| percentiles, (value, |grad f|) histogram) per timestep, only
# for the fields some scene shades or gives a gradient-based transfer function; with
# gradients.cache (default) also the gradient itself, <field>.grad.npy in the store entry,
# which the render jobs of every scene over that field reuse (computed once per field and step).
rule gradients:
    input:
        lambda w: plan.store_file(CFG, w.run, int(w.tid), "timestep", "json"),
    output:
        **rf.gradient_outputs(CFG, f"{DATA}/{{run}}/store/{VARIANT}/{{tid}}/{{field}}"),
    params:
        entry=lambda w, input: os.path.dirname(input[0]),
        bins=CFG["gradients"]["bins"],
        cache=lambda w, output: f"--cache {output.cache}" if "cache" in output.keys() else "",
    log:
        f"{LOGS}/gradients/{{run}}_{{tid}}_{{field}}.log",
    resources:
        mem_mb=lambda w: plan.mem_mb_gradients(CFG, w.run),
    shell:
        "python -m volpipe.cli workflow gradients --store {params.entry} --field {wildcards.field} "
        "--bins {params.bins} {params.cache} --out {output.json:q} > {log} 2>&1"
