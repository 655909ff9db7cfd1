from visrssi.logs import to_log_file
from visrssi.parse import ParseSettings, parse_session, write_result

with to_log_file(snakemake.log[0]):
    result = parse_session(
        snakemake.input.payloads,
        snakemake.input.session,
        snakemake.input.site,
        ParseSettings(**snakemake.params.settings["parse"]),
        session=snakemake.wildcards.session,
    )
    write_result(result, **snakemake.output)
