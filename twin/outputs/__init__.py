"""What is written: result folders and the output-folder rule (files), figures (plots), the paper's report
(report, paper_report) and the meshcat view (view)."""
