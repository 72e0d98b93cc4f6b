// Renders specs/RUN.json with fields/RUN.vti as a Slurm chain per run, from Nextflow on the
// login node (the process only submits and waits; give it the local executor). The chain's
// folder is under params.renders, on the shared filesystem (Nextflow's work folder may be
// node-local). Usage: nextflow run render.nf --renders /shared/renders
params.specs = 'specs/*.json'
params.renders = "${launchDir}/renders"

process render {
    input:
    tuple val(run), path(spec), path(field)

    output:
    path "${run}.report.json"

    script:
    """
    tracevol submit ${spec} --field ${field} --to slurm --out ${params.renders}/${run} \
        --frames-per-task 24 --wait
    cp ${params.renders}/${run}/report.json ${run}.report.json
    """
}

workflow {
    Channel.fromPath(params.specs)
        | map { spec -> tuple(spec.baseName, spec, file("fields/${spec.baseName}.vti")) }
        | render
}
